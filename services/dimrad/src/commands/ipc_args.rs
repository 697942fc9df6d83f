//! The options every command that talks to the running system shares:
//! which settings file, iceoryx2 configuration and service prefix.

use std::path::{Path, PathBuf};

use dimrad_ipc::settings::IpcOverrides;
use dimrad_ipc::IpcSettings;

/// Where the running system is.
#[derive(Debug, Clone, clap::Args)]
pub struct IpcArgs {
    /// The DimRad settings file ([ipc] and the processes' sections).
    #[arg(long, default_value = "config/dimrad.toml")]
    pub config: PathBuf,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub overrides: IpcOverrides,
}

impl IpcArgs {
    /// The settings file, if it exists (every process falls back to its
    /// defaults without one).
    pub fn config_file(&self) -> Option<&Path> {
        self.config.exists().then_some(self.config.as_path())
    }

    /// The IPC settings in force.
    pub fn settings(&self) -> anyhow::Result<IpcSettings> {
        Ok(self.overrides.settings(self.config_file())?)
    }
}
