//! Loading one process's section of `config/dimrad.toml`, and the `[ipc]`
//! section every process shares.
//!
//! ```
//! use dimrad_ipc::settings::{load_section, IpcOverrides, IpcSection};
//!
//! let dir = std::env::temp_dir().join(format!("dimrad-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("dimrad.toml");
//! std::fs::write(&path, "[ipc]\nservice_prefix = \"bench\"\n")?;
//! let ipc: IpcSection = load_section(&path, "ipc")?;
//! assert_eq!(ipc.resolve(&IpcOverrides::default()).service_prefix, "bench");
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

use crate::{IpcSettings, Transport};

/// Why `config/dimrad.toml` could not be used.
#[derive(Debug, Error)]
pub enum SettingsError {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file or a section is malformed; the message names the key.
    #[error("{}: [{section}]: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The section.
        section: String,
        /// TOML's message.
        message: String,
    },
}

/// Reads the section `section` (a dotted path such as `radar_reader`) of
/// the TOML file at `path` into `T`; a missing section gives `T`'s defaults.
/// Other sections are not looked at (they belong to other processes).
pub fn load_section<T: serde::de::DeserializeOwned + Default>(
    path: &Path,
    section: &str,
) -> Result<T, SettingsError> {
    let text = std::fs::read_to_string(path).map_err(|error| SettingsError::Read {
        path: path.to_owned(),
        error,
    })?;
    let parse_error = |message: String| SettingsError::Parse {
        path: path.to_owned(),
        section: section.to_owned(),
        message,
    };
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| parse_error(e.to_string()))?;
    let mut value = Some(toml::Value::Table(table));
    for key in section.split('.') {
        value = value.and_then(|v| v.as_table().and_then(|t| t.get(key)).cloned());
    }
    match value {
        None => Ok(T::default()),
        Some(value) => value
            .try_into()
            .map_err(|e: toml::de::Error| parse_error(e.message().trim().to_owned())),
    }
}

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
    pub transport: Option<Transport>,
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
    #[arg(long, value_enum)]
    pub ipc_transport: Option<Transport>,
}

impl IpcOverrides {
    /// The settings in force: these overrides, then the `[ipc]` section of
    /// `config` (when a settings file is given), then the defaults.
    pub fn settings(&self, config: Option<&Path>) -> Result<IpcSettings, SettingsError> {
        let section = match config {
            Some(path) => load_section::<IpcSection>(path, "ipc")?,
            None => IpcSection::default(),
        };
        Ok(section.resolve(self))
    }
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
        let dir = std::env::temp_dir().join(format!("dimrad-ipc-settings-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("dimrad.toml");
        std::fs::write(
            &path,
            "[ipc]\nservice_prefix = \"from-file\"\ntransport = \"unix-socket\"\n",
        )
        .unwrap();
        let none = IpcOverrides::default();
        assert_eq!(none.settings(None).unwrap(), IpcSettings::default());
        let from_file = none.settings(Some(&path)).unwrap();
        assert_eq!(from_file.service_prefix, "from-file");
        assert_eq!(from_file.transport, Transport::UnixSocket);
        assert_eq!(
            from_file.iceoryx2_config,
            IpcSettings::default().iceoryx2_config
        );
        let overridden = IpcOverrides {
            ipc_prefix: Some("from-cli".into()),
            iceoryx2_config: Some("other.toml".into()),
            ipc_transport: Some(Transport::SharedMemory),
        }
        .settings(Some(&path))
        .unwrap();
        assert_eq!(overridden.service_prefix, "from-cli");
        assert_eq!(overridden.iceoryx2_config, PathBuf::from("other.toml"));
        assert_eq!(overridden.transport, Transport::SharedMemory);
        std::fs::write(&path, "[ipc]\nprefix = 1\n").unwrap();
        let error = none.settings(Some(&path)).unwrap_err().to_string();
        assert!(
            error.contains("[ipc]") && error.contains("prefix"),
            "{error}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
