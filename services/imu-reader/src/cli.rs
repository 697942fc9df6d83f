//! The command line of `dimrad-imu-reader` and how its options override
//! `[imu_reader]`.

use std::path::PathBuf;

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_runtime::startup::Started;
use dimrad_settings::cli::{given_over, ConfigArg, SimOverrides};

use crate::{ImuReaderSettings, ImuRunOptions, ImuSourceChoice, MountChoice};

/// DimRad's IMU reader.
#[derive(Debug, Parser)]
#[command(name = "dimrad-imu-reader", version)]
pub struct Args {
    /// The settings file (this process uses [imu_reader], [imu_filter],
    /// [sim], [ipc] and [realtime]).
    #[command(flatten)]
    pub config: ConfigArg,
    /// The source (overrides [imu_reader] source).
    #[arg(long, value_enum)]
    pub source: Option<ImuSourceChoice>,
    /// The WT901's serial port (overrides port).
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Its baud rate (overrides baud).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1200..=12_000_000))]
    pub baud: Option<u32>,
    /// How the module is mounted (overrides mount).
    #[arg(long, value_enum)]
    pub mount: Option<MountChoice>,
    /// Serial silence in ms that counts as device loss (overrides data_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    pub data_timeout_ms: Option<u64>,
    /// The imu.csv to replay (overrides csv).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Replay or simulate as fast as possible.
    #[arg(long)]
    pub no_pace: bool,
    /// Overrides of [sim].
    #[command(flatten)]
    pub sim: SimOverrides,
    /// Stop after this many samples.
    #[arg(long, default_value_t = 0)]
    pub samples: u64,
    /// Sensor-clock time in ns of the csv's or simulation's t = 0 (default: now).
    #[arg(long)]
    pub clock_origin_ns: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub ipc: IpcOverrides,
}

impl Args {
    /// `[imu_reader]` of the settings file with the options given written
    /// over it.
    pub fn reader_settings(&self, file: &ImuReaderSettings) -> ImuReaderSettings {
        let mut settings = file.clone();
        given_over(&mut settings.source, &self.source);
        given_over(&mut settings.port, &self.port);
        given_over(&mut settings.baud, &self.baud);
        given_over(&mut settings.mount, &self.mount);
        given_over(&mut settings.data_timeout_ms, &self.data_timeout_ms);
        given_over(&mut settings.csv, &self.csv);
        if self.no_pace {
            settings.pace = false;
            settings.sim.pace = false;
        }
        self.sim.apply(&mut settings.sim);
        settings
    }

    /// The reader's run options: the start-up's, then these options'.
    pub fn run_options(&self, started: Started) -> ImuRunOptions {
        ImuRunOptions {
            ipc: started.ipc,
            shutdown: started.shutdown,
            max_samples: self.samples,
            clock_origin_ns: self.clock_origin_ns,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_given_override_the_file_and_the_rest_is_kept() {
        let file = ImuReaderSettings::default();
        let args = Args::try_parse_from([
            "dimrad-imu-reader",
            "--baud",
            "115200",
            "--csv",
            "walk/imu.csv",
            "--no-pace",
            "--sim-seed",
            "3",
        ])
        .unwrap();
        let settings = args.reader_settings(&file);
        assert_eq!(settings.baud, 115_200);
        assert_eq!(settings.csv, PathBuf::from("walk/imu.csv"));
        assert!(!settings.pace && !settings.sim.pace);
        assert_eq!(settings.sim.seed, 3);
        assert_eq!(settings.sim.speed, file.sim.speed);
        assert_eq!(settings.port, file.port);
        let none = Args::try_parse_from(["dimrad-imu-reader"]).unwrap();
        assert_eq!(none.reader_settings(&file), file);
        assert!(Args::try_parse_from(["dimrad-imu-reader", "--baud", "300"]).is_err());
    }
}
