//! The command line of `dimrad-bridge` and how its options override
//! `[bridge]`.

use std::path::PathBuf;

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::bridge::{BridgeEncoding, BridgeSettings};
use dimrad_settings::cli::{given_over, ConfigArg};

/// DimRad's bridge to other machines (zenoh).
#[derive(Debug, Parser)]
#[command(name = "dimrad-bridge", version)]
pub struct Args {
    /// The settings file (this process uses [bridge] and [ipc]).
    #[command(flatten)]
    pub config: ConfigArg,
    /// The zenoh configuration file (overrides [bridge] zenoh_config).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// This leg's name in the keys (overrides [bridge] leg_id).
    #[arg(long)]
    pub leg_id: Option<String>,
    /// raw or json (overrides [bridge] encoding).
    #[arg(long, value_enum)]
    pub encoding: Option<EncodingArg>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub ipc: IpcOverrides,
}

/// `--encoding`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EncodingArg {
    /// Each sample's own bytes.
    Raw,
    /// One JSON object per sample.
    Json,
}

impl Args {
    /// `[bridge]` of the settings file with the options given written over
    /// it, checked again (a `--leg-id` must be a key chunk too).
    pub fn bridge_settings(&self, file: &BridgeSettings) -> anyhow::Result<BridgeSettings> {
        let mut settings = file.clone();
        given_over(&mut settings.zenoh_config, &self.zenoh_config);
        given_over(&mut settings.leg_id, &self.leg_id);
        if let Some(encoding) = self.encoding {
            settings.encoding = match encoding {
                EncodingArg::Raw => BridgeEncoding::Raw,
                EncodingArg::Json => BridgeEncoding::Json,
            };
        }
        settings
            .validate()
            .map_err(|error| anyhow::anyhow!("command line: bridge.{error}"))?;
        Ok(settings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_given_override_the_file_and_are_checked() {
        let file = BridgeSettings::default();
        let args = Args::try_parse_from([
            "b",
            "--leg-id",
            "left",
            "--encoding",
            "json",
            "--zenoh-config",
            "z.json5",
        ])
        .unwrap();
        let settings = args.bridge_settings(&file).unwrap();
        assert_eq!(settings.leg_id, "left");
        assert_eq!(settings.encoding, BridgeEncoding::Json);
        assert_eq!(settings.zenoh_config, PathBuf::from("z.json5"));
        assert_eq!(settings.targets, file.targets);
        let none = Args::try_parse_from(["b"]).unwrap();
        assert_eq!(none.bridge_settings(&file).unwrap(), file);
        let bad = Args::try_parse_from(["b", "--leg-id", "a/b"]).unwrap();
        let error = bad.bridge_settings(&file).unwrap_err().to_string();
        assert!(
            error.starts_with("command line: bridge.leg_id = \"a/b\""),
            "{error}"
        );
    }
}
