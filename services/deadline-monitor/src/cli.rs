//! The command line of `dimrad-deadline-monitor` and how its options
//! override `[deadline_monitor]`.

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{given_over, ConfigArg};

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
        given_over(&mut settings.report_interval_ms, &self.report_interval_ms);
        settings
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_interval_option_overrides_the_file() {
        let file = DeadlineMonitorSettings::default();
        let args = Args::try_parse_from(["m", "--report-interval-ms", "250"]).unwrap();
        assert_eq!(args.monitor_settings(&file).report_interval_ms, 250);
        let none = Args::try_parse_from(["m"]).unwrap();
        assert_eq!(none.monitor_settings(&file), file);
        assert!(Args::try_parse_from(["m", "--report-interval-ms", "0"]).is_err());
    }
}
