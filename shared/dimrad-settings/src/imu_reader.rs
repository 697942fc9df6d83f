//! `[imu_reader]` of `config/dimrad.toml`: the IMU reader's settings
//! (docs/sensors.md lists every key and default), with command-line
//! overrides applied by the binary; range-checked with the rest of the
//! settings document (`crate::Settings`).

use std::path::PathBuf;

use dimrad_core::settings::{check_range, InvalidSetting};
use dimrad_dimensioning::inclination::ImuFilterConfig;
use dimrad_runtime::realtime::RealtimeSection;
use dimrad_sim::live::LiveSimSettings;
use serde::Deserialize;

use crate::radar_reader::{check_backoff, BAUD_RANGE, MAX_TIMEOUT_MS};

/// Which source the reader publishes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ImuSourceChoice {
    /// A WitMotion WT901 on a serial port.
    Serial,
    /// A recording's `imu.csv`.
    Csv,
    /// The simulator of `[sim]`, live.
    Sim,
}

/// How the WT901 sits on the plate ([`Wt901Mount`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum MountChoice {
    /// Module X forward, Z up.
    XForwardZUp,
    /// Module X forward, Z down (upside down).
    XForwardZDown,
}

/// `[imu_reader]` of `config/dimrad.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuReaderSettings {
    /// The source.
    pub source: ImuSourceChoice,
    /// The WT901's serial port.
    pub port: PathBuf,
    /// Its baud rate.
    pub baud: u32,
    /// How the module is mounted.
    pub mount: MountChoice,
    /// Time without a valid reading (silence, or bytes that never decode)
    /// after which the device counts as lost, ms.
    pub data_timeout_ms: u64,
    /// The `imu.csv` to replay.
    pub csv: PathBuf,
    /// Pace the csv at its sample times (false: as fast as possible).
    pub pace: bool,
    /// First delay after a device loss, ms.
    pub initial_backoff_ms: u64,
    /// Longest delay between attempts, ms.
    pub max_backoff_ms: u64,
    /// `[imu_reader.realtime]`: this process's overrides of `[realtime]`
    /// (`dimrad_runtime::realtime`).
    pub realtime: RealtimeSection,
    /// The inclination filter and gait-phase detector: the top-level
    /// `[imu_filter]` section, shared with the DSP worker and every replay.
    #[serde(skip)]
    pub filter: ImuFilterConfig,
    /// The live simulation: the top-level `[sim]` section, shared with the
    /// radar reader so that both simulate the same approach.
    #[serde(skip)]
    pub sim: LiveSimSettings,
}

impl Default for ImuReaderSettings {
    fn default() -> Self {
        Self {
            source: ImuSourceChoice::Sim,
            port: PathBuf::from("/dev/ttyUSB0"),
            baud: 115_200,
            mount: MountChoice::XForwardZUp,
            data_timeout_ms: 1000,
            csv: PathBuf::new(),
            pace: true,
            initial_backoff_ms: 100,
            max_backoff_ms: 2000,
            realtime: RealtimeSection::default(),
            filter: ImuFilterConfig::default(),
            sim: LiveSimSettings::default(),
        }
    }
}

impl ImuReaderSettings {
    /// Checks every key's range; the error names the key below
    /// `[imu_reader]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("baud", self.baud, BAUD_RANGE.0, BAUD_RANGE.1)?;
        check_range("data_timeout_ms", self.data_timeout_ms, 1, MAX_TIMEOUT_MS)?;
        check_backoff(self.initial_backoff_ms, self.max_backoff_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_data_timeout_of_zero_is_refused() {
        assert!(ImuReaderSettings::default().validate().is_ok());
        let settings = ImuReaderSettings {
            data_timeout_ms: 0,
            ..ImuReaderSettings::default()
        };
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "data_timeout_ms = 0: expected 1 to 600000"
        );
    }
}
