//! The reader's settings: the `[radar_reader]` section of
//! `config/dimrad.toml` (docs/sensors.md lists every key and default), with
//! command-line overrides applied by the binary; range-checked with the rest
//! of the settings document (`crate::Settings`).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use dimrad_core::settings::{check_range, InvalidSetting};
use dimrad_runtime::realtime::RealtimeSection;
use dimrad_sim::live::LiveSimSettings;
use serde::Deserialize;

/// Which source the reader publishes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SourceChoice {
    /// The IWR1642's CLI and data serial ports: point clouds.
    Uart,
    /// The DCA1000's raw-mode UDP stream: raw cubes.
    Dca1000,
    /// A recording's `adc_data.bin` (cubes) or `uart.dat` (point clouds).
    Replay,
    /// The simulator of `[sim]`, live (cubes).
    Sim,
}

/// Which file of a recording [`SourceChoice::Replay`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ReplayFile {
    /// `adc_data.bin` if present, else `uart.dat`.
    Auto,
    /// `adc_data.bin`.
    Adc,
    /// `uart.dat`.
    Uart,
}

/// `[radar_reader]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadarReaderSettings {
    /// The source.
    pub source: SourceChoice,
    /// The radar configuration sent to the device and used to size frames.
    pub radar_cfg: PathBuf,
    /// `[radar_reader.uart]`.
    pub uart: UartSettings,
    /// `[radar_reader.dca1000]`.
    pub dca1000: Dca1000Settings,
    /// `[radar_reader.replay]`.
    pub replay: ReplaySettings,
    /// `[radar_reader.reconnect]`.
    pub reconnect: ReconnectSettings,
    /// `[radar_reader.realtime]`: this process's overrides of `[realtime]`
    /// (`dimrad_runtime::realtime`).
    pub realtime: RealtimeSection,
    /// The live simulation: the top-level `[sim]` section, shared with the
    /// IMU reader so that both simulate the same approach.
    #[serde(skip)]
    pub sim: LiveSimSettings,
}

impl Default for RadarReaderSettings {
    fn default() -> Self {
        Self {
            source: SourceChoice::Sim,
            radar_cfg: PathBuf::from("config/iwr1642_dimrad.cfg"),
            uart: UartSettings::default(),
            dca1000: Dca1000Settings::default(),
            replay: ReplaySettings::default(),
            reconnect: ReconnectSettings::default(),
            realtime: RealtimeSection::default(),
            sim: LiveSimSettings::default(),
        }
    }
}

/// `[radar_reader.uart]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UartSettings {
    /// The CLI (configuration) port.
    pub cli_port: PathBuf,
    /// The data port.
    pub data_port: PathBuf,
    /// Baud rate of the CLI port.
    pub cli_baud: u32,
    /// Baud rate of the data port.
    pub data_baud: u32,
    /// How long the device may take to answer one CLI line.
    pub reply_timeout_ms: u64,
    /// Data-port silence after which the device counts as lost.
    pub data_timeout_ms: u64,
}

impl Default for UartSettings {
    fn default() -> Self {
        Self {
            cli_port: PathBuf::from("/dev/ttyACM0"),
            data_port: PathBuf::from("/dev/ttyACM1"),
            cli_baud: 115_200,
            data_baud: 921_600,
            reply_timeout_ms: 1000,
            data_timeout_ms: 2000,
        }
    }
}

impl UartSettings {
    /// [`UartSettings::reply_timeout_ms`] as a duration.
    pub fn reply_timeout(&self) -> Duration {
        Duration::from_millis(self.reply_timeout_ms)
    }

    /// [`UartSettings::data_timeout_ms`] as a duration.
    pub fn data_timeout(&self) -> Duration {
        Duration::from_millis(self.data_timeout_ms)
    }
}

/// `[radar_reader.dca1000]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dca1000Settings {
    /// Address and port the data stream arrives on: the host address the
    /// DCA1000 sends to (192.168.33.30, port 4098, its factory setting).
    pub bind: SocketAddr,
    /// The only sender whose datagrams are taken: the board (factory
    /// setting 192.168.33.180, data port 4098); port 0 takes any port of
    /// that address. Datagrams of any other sender are counted and dropped.
    pub source: SocketAddr,
    /// Frames the reassembler keeps open for reordered packets.
    pub frame_slots: usize,
}

impl Default for Dca1000Settings {
    fn default() -> Self {
        Self {
            bind: SocketAddr::from(([192, 168, 33, 30], 4098)),
            source: SocketAddr::from(([192, 168, 33, 180], 4098)),
            frame_slots: dimrad_core::dca1000::DEFAULT_FRAME_SLOTS,
        }
    }
}

/// `[radar_reader.replay]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplaySettings {
    /// The recording directory (conventions §3.5); its `radar.cfg` replaces
    /// `radar_cfg`.
    pub recording: PathBuf,
    /// Which capture to replay.
    pub file: ReplayFile,
    /// Pace frames at the frame period (false: as fast as possible).
    pub pace: bool,
    /// How long the reader keeps its services open after the last frame of
    /// a replay (or of a simulation that does not loop), so that
    /// subscribers can take the frames still queued, ms.
    pub linger_ms: u64,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        Self {
            recording: PathBuf::new(),
            file: ReplayFile::Auto,
            pace: true,
            linger_ms: 1000,
        }
    }
}

/// `[radar_reader.reconnect]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReconnectSettings {
    /// First delay after a device loss.
    pub initial_backoff_ms: u64,
    /// Longest delay between attempts.
    pub max_backoff_ms: u64,
}

impl Default for ReconnectSettings {
    fn default() -> Self {
        Self {
            initial_backoff_ms: 100,
            max_backoff_ms: 2000,
        }
    }
}

impl ReconnectSettings {
    /// The backoff these settings describe.
    pub fn backoff(&self) -> dimrad_runtime::runtime::Backoff {
        dimrad_runtime::runtime::Backoff::new(
            Duration::from_millis(self.initial_backoff_ms),
            Duration::from_millis(self.max_backoff_ms),
        )
    }
}

/// Baud rates a serial port may be set to.
pub const BAUD_RANGE: (u32, u32) = (1200, 12_000_000);
/// Longest timeout or backoff of a reader, ms (10 minutes).
pub const MAX_TIMEOUT_MS: u64 = 600_000;

impl RadarReaderSettings {
    /// Checks every key's range; the error names the key below
    /// `[radar_reader]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.uart.validate().map_err(|e| e.within("uart"))?;
        check_range("dca1000.frame_slots", self.dca1000.frame_slots, 1, 64)?;
        check_range("replay.linger_ms", self.replay.linger_ms, 0, MAX_TIMEOUT_MS)?;
        self.reconnect.validate().map_err(|e| e.within("reconnect"))
    }
}

impl UartSettings {
    /// Baud rates of 1200 to 12 Mbaud, timeouts of 1 ms to 10 minutes.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("cli_baud", self.cli_baud, BAUD_RANGE.0, BAUD_RANGE.1)?;
        check_range("data_baud", self.data_baud, BAUD_RANGE.0, BAUD_RANGE.1)?;
        check_range("reply_timeout_ms", self.reply_timeout_ms, 1, MAX_TIMEOUT_MS)?;
        check_range("data_timeout_ms", self.data_timeout_ms, 1, MAX_TIMEOUT_MS)
    }
}

impl ReconnectSettings {
    /// A first delay of 1 ms to 10 minutes, a longest delay of at least
    /// the first.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_backoff(self.initial_backoff_ms, self.max_backoff_ms)
    }
}

/// The reconnect backoff of a sensor reader (`initial_backoff_ms`,
/// `max_backoff_ms`): a first delay of 1 ms to 10 minutes, a longest delay
/// of at least the first.
pub(crate) fn check_backoff(initial_ms: u64, max_ms: u64) -> Result<(), InvalidSetting> {
    check_range("initial_backoff_ms", initial_ms, 1, MAX_TIMEOUT_MS)?;
    check_range("max_backoff_ms", max_ms, initial_ms, MAX_TIMEOUT_MS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_keys_are_named_below_their_subsection() {
        assert!(RadarReaderSettings::default().validate().is_ok());
        let mut settings = RadarReaderSettings::default();
        settings.uart.reply_timeout_ms = 0;
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "uart.reply_timeout_ms = 0: expected 1 to 600000"
        );
        let mut settings = RadarReaderSettings::default();
        settings.reconnect.max_backoff_ms = 1;
        assert_eq!(
            settings.validate().unwrap_err().key,
            "reconnect.max_backoff_ms"
        );
    }
}
