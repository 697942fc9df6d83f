//! The command line of `dimrad-deadline-monitor` and how its options
//! override `[deadline_monitor]`.

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::ConfigArg;

use crate::DeadlineMonitorSettings;

/// DimRad's deadline monitor.
#[derive(Debug, Parser)]
#[command(name = "dimrad-deadline-monitor", version)]
pub struct Args {
    /// The settings file (this process uses [deadline_monitor], [ipc] and
    /// [realtime]).
    #[command(flatten)]
    pub config: ConfigArg,
    /// Report interval in ms (overrides report_interval_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub report_interval_ms: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub ipc: IpcOverrides,
}

impl Args {
    /// `[deadline_monitor]` of the settings file with the options given
    /// written over it.
    pub fn monitor_settings(&self, file: &DeadlineMonitorSettings) -> DeadlineMonitorSettings {
        let mut settings = *file;
        if let Some(ms) = self.report_interval_ms {
            settings.report_interval_ms = ms;
        }
        settings
    }
}
