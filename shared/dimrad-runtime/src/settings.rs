//! The `[ipc]` section of `config/dimrad.toml` every process shares, and
//! the command-line options that override it (the whole settings document
//! is `dimrad-settings`).
//!
//! ```
//! use dimrad_runtime::settings::{IpcOverrides, IpcSection};
//!
//! let ipc: IpcSection = toml::from_str("service_prefix = \"bench\"\n")?;
//! assert_eq!(ipc.resolve(&IpcOverrides::default()).service_prefix, "bench");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::PathBuf;

use clap::builder::TypedValueParser;

use serde::Deserialize;

use dimrad_ipc::{IpcSettings, Transport};

/// `[ipc]`: where the iceoryx2 configuration is, the service prefix and
/// the transport.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpcSection {
    /// The iceoryx2 configuration file (default `config/iceoryx2.toml`).
    pub iceoryx2_config: Option<PathBuf>,
    /// The service-name prefix (default `dimrad`).
    pub service_prefix: Option<String>,
    /// `"shared-memory"` (default) or `"unix-socket"`.
    #[serde(deserialize_with = "transport_by_name")]
    pub transport: Option<Transport>,
}

/// A transport given by its name ([`Transport::NAMES`]).
fn transport_by_name<'de, D: serde::Deserializer<'de>>(
    input: D,
) -> Result<Option<Transport>, D::Error> {
    let name = String::deserialize(input)?;
    name.parse().map(Some).map_err(serde::de::Error::custom)
}

/// The command-line options of every process that override `[ipc]`
/// (flattened into each one's arguments).
#[derive(Debug, Clone, Default, PartialEq, Eq, clap::Args)]
pub struct IpcOverrides {
    /// Service-name prefix (overrides ipc.service_prefix of the settings file).
    #[arg(long)]
    pub ipc_prefix: Option<String>,
    /// iceoryx2 configuration file (overrides ipc.iceoryx2_config of the settings file).
    #[arg(long)]
    pub iceoryx2_config: Option<PathBuf>,
    /// How frames travel between the processes (overrides ipc.transport of the settings file).
    #[arg(long, value_parser = transport_arg())]
    pub ipc_transport: Option<Transport>,
}

/// The command-line parser of a [`Transport`]: its name, the names listed
/// in `--help` and in the error for any other.
pub fn transport_arg() -> impl TypedValueParser<Value = Transport> {
    clap::builder::PossibleValuesParser::new(Transport::NAMES)
        .map(|name| name.parse::<Transport>().expect("one of Transport::NAMES"))
}

impl IpcSection {
    /// The settings in force: command-line values first, then this
    /// section's, then the defaults.
    pub fn resolve(&self, overrides: &IpcOverrides) -> IpcSettings {
        let defaults = IpcSettings::default();
        IpcSettings {
            iceoryx2_config: overrides
                .iceoryx2_config
                .clone()
                .or_else(|| self.iceoryx2_config.clone())
                .unwrap_or(defaults.iceoryx2_config),
            service_prefix: overrides
                .ipc_prefix
                .clone()
                .or_else(|| self.service_prefix.clone())
                .unwrap_or(defaults.service_prefix),
            transport: overrides
                .ipc_transport
                .or(self.transport)
                .unwrap_or(defaults.transport),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_then_file_then_defaults() {
        let none = IpcOverrides::default();
        assert_eq!(IpcSection::default().resolve(&none), IpcSettings::default());
        let section: IpcSection =
            toml::from_str("service_prefix = \"from-file\"\ntransport = \"unix-socket\"\n")
                .unwrap();
        let from_file = section.resolve(&none);
        assert_eq!(from_file.service_prefix, "from-file");
        assert_eq!(from_file.transport, Transport::UnixSocket);
        assert_eq!(
            from_file.iceoryx2_config,
            IpcSettings::default().iceoryx2_config
        );
        let overridden = section.resolve(&IpcOverrides {
            ipc_prefix: Some("from-cli".into()),
            iceoryx2_config: Some("other.toml".into()),
            ipc_transport: Some(Transport::SharedMemory),
        });
        assert_eq!(overridden.service_prefix, "from-cli");
        assert_eq!(overridden.iceoryx2_config, PathBuf::from("other.toml"));
        assert_eq!(overridden.transport, Transport::SharedMemory);
        assert!(toml::from_str::<IpcSection>("prefix = 1\n").is_err());
        let error = toml::from_str::<IpcSection>("transport = \"pigeon\"\n").unwrap_err();
        assert!(
            error
                .to_string()
                .contains("no transport \"pigeon\" (expected shared-memory or unix-socket)"),
            "{error}"
        );
    }
}
