//! `[bridge]` of `config/dimrad.toml`: what `dimrad-bridge` republishes on
//! zenoh, under which keys, in which encoding, and the zenoh configuration
//! file (mode, endpoints, TLS and user/password authentication).

use std::path::PathBuf;

use dimrad_core::settings::InvalidSetting;
use serde::Deserialize;

/// How the bridge encodes each sample on zenoh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BridgeEncoding {
    /// The sample's own bytes (`application/octet-stream`, the type name as
    /// schema): what the remote subscribers of Rust and Python read.
    #[default]
    Raw,
    /// One JSON object per sample (`application/json`), for dashboards and
    /// browsers; stair events as `dimrad run --json` shows them.
    Json,
}

/// Longest leg id: one chunk of a zenoh key.
pub const MAX_LEG_ID_LEN: usize = 64;

/// `[bridge]`.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeSettings {
    /// This leg's name in the keys: `dimrad/<leg_id>/stairs/events`.
    pub leg_id: String,
    /// The zenoh configuration file (JSON5), relative to the working
    /// directory.
    pub zenoh_config: PathBuf,
    /// `raw` or `json`.
    pub encoding: BridgeEncoding,
    /// Also republish `stairs/targets` (each frame's target list).
    pub targets: bool,
}

impl Default for BridgeSettings {
    fn default() -> Self {
        Self {
            leg_id: "leg".to_owned(),
            zenoh_config: PathBuf::from("config/zenoh-bridge.json5"),
            encoding: BridgeEncoding::Raw,
            targets: false,
        }
    }
}

impl BridgeSettings {
    /// Checks the keys; the error names the key below `[bridge]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_leg_id(&self.leg_id)?;
        if self.zenoh_config.as_os_str().is_empty() {
            return Err(InvalidSetting::new(
                "zenoh_config",
                "\"\"",
                "the path of a zenoh configuration file",
            ));
        }
        Ok(())
    }
}

/// A leg id is one chunk of a zenoh key: 1 to [`MAX_LEG_ID_LEN`] ASCII
/// letters, digits, `-`, `_` or `.`.
pub fn check_leg_id(leg_id: &str) -> Result<(), InvalidSetting> {
    let valid_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    if leg_id.is_empty() || leg_id.len() > MAX_LEG_ID_LEN || !leg_id.chars().all(valid_char) {
        return Err(InvalidSetting::new(
            "leg_id",
            format!("{leg_id:?}"),
            format!(
                "1 to {MAX_LEG_ID_LEN} ASCII letters, digits, '-', '_' or '.' (one chunk of \
                 the zenoh key dimrad/<leg_id>/...)"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_in_bridge_name_the_file_line_and_key() {
        let error = crate::Settings::parse("[bridge]\nleg_id = \"a/b\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            error.starts_with("x.toml:2: bridge.leg_id = \"a/b\": expected 1 to 64"),
            "{error}"
        );
        let error = crate::Settings::parse("[bridge]\nencoding = \"xml\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(error.starts_with("x.toml:2:"), "{error}");
        assert!(error.contains("raw") && error.contains("json"), "{error}");
        let shipped = crate::Settings::parse(crate::DEFAULT_SETTINGS, "dimrad.toml").unwrap();
        assert_eq!(shipped.bridge, BridgeSettings::default());
    }

    #[test]
    fn a_leg_id_must_be_one_key_chunk() {
        assert!(check_leg_id("leg-7_left.2").is_ok());
        for bad in ["", "a/b", "leg*", "$x", "with space", &"x".repeat(65)] {
            let error = check_leg_id(bad).unwrap_err().to_string();
            assert!(error.starts_with("leg_id = \""), "{error}");
        }
    }
}
