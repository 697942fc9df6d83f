//! The reader's settings: the `[radar_reader]` section of
//! `config/dimrad.toml` (docs/sensors.md lists every key and default), with
//! command-line overrides applied by the binary.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use dimrad_ipc::realtime::RealtimeSection;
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
    /// (`dimrad_ipc::realtime`).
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
    pub fn backoff(&self) -> dimrad_ipc::runtime::Backoff {
        dimrad_ipc::runtime::Backoff::new(
            Duration::from_millis(self.initial_backoff_ms),
            Duration::from_millis(self.max_backoff_ms),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dimrad_ipc::settings::load_section;

    #[test]
    fn keys_are_read_and_unknown_keys_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dimrad.toml");
        std::fs::write(
            &path,
            "[dsp]\nwhatever = 1\n[radar_reader]\nsource = \"dca1000\"\n[radar_reader.uart]\nreply_timeout_ms = 250\n",
        )
        .unwrap();
        let settings: RadarReaderSettings = load_section(&path, "radar_reader").unwrap();
        assert_eq!(settings.source, SourceChoice::Dca1000);
        assert_eq!(settings.uart.reply_timeout_ms, 250);
        assert_eq!(settings.uart.data_baud, 921_600);
        std::fs::write(&path, "[radar_reader.uart]\nreply_timeout = 250\n").unwrap();
        let error = load_section::<RadarReaderSettings>(&path, "radar_reader").unwrap_err();
        assert!(
            error.to_string().contains("unknown field `reply_timeout`"),
            "{error}"
        );
        assert!(error.to_string().contains("[radar_reader]"), "{error}");
    }

    #[test]
    fn the_shipped_file_states_the_defaults() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/dimrad.toml");
        let shipped: RadarReaderSettings = load_section(&path, "radar_reader").unwrap();
        assert_eq!(shipped, RadarReaderSettings::default());
        let sim: LiveSimSettings = load_section(&path, "sim").unwrap();
        assert_eq!(sim, LiveSimSettings::default());
    }
}
