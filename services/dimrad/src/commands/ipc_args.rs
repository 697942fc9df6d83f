//! The options every command that talks to the running system shares:
//! which settings file, iceoryx2 configuration and service prefix.

use std::path::PathBuf;

use dimrad_ipc::IpcSettings;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::LoadedSettings;

/// Where the running system is.
#[derive(Debug, Clone, clap::Args)]
pub struct IpcArgs {
    /// The DimRad settings file ([ipc] and the processes' sections); a
    /// file given that does not exist is an error. Default:
    /// config/dimrad.toml if it exists, else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub overrides: IpcOverrides,
}

impl IpcArgs {
    /// The settings document (read, parsed and range-checked whole).
    pub fn load(&self) -> anyhow::Result<LoadedSettings> {
        Ok(LoadedSettings::load(self.config.as_deref())?)
    }

    /// The IPC settings in force.
    pub fn settings(&self) -> anyhow::Result<IpcSettings> {
        Ok(self.load()?.settings.ipc.resolve(&self.overrides))
    }
}
