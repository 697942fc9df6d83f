//! The worker's settings: `[dsp_worker]` of `config/dimrad.toml` (every key
//! and default in docs/running.md), validated at start-up with errors that
//! name the key.

use std::path::PathBuf;

use dimrad_ipc::realtime::RealtimeSection;
use serde::Deserialize;
use thiserror::Error;

/// Which radar frames the worker processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RadarInput {
    /// Raw ADC cubes (`radar/cube`: DCA1000, replayed adc_data.bin, sim)
    /// through the host DSP chain.
    Cube,
    /// The chip's point clouds (`radar/points`: UART, replayed uart.dat).
    Points,
}

/// How the worker waits for its next radar frame (docs/latency.md has
/// the measurements behind the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum WaitStrategy {
    /// Block in the WaitSet until a frame or an IMU sample is signalled.
    Event,
    /// After each turn poll the radar and IMU subscribers for up to
    /// `spin_us`, then block as `event`.
    SpinThenBlock,
    /// Block until `wake_before_us` before the next expected frame (the
    /// last frame's publication by its reader plus the frame period; an earlier frame
    /// still wakes the worker), then poll until it has arrived, at most
    /// `wake_before_us + spin_us`, then block as `event`.
    TimeTriggered,
    /// Block on the radar's event alone, without a WaitSet: the IMU
    /// samples wait in their subscriber's buffer and are taken when a
    /// frame arrives (and at least every 100 ms); only while a frame waits
    /// for its IMU sample does the worker block on the IMU's event. The
    /// worker wakes once per frame instead of once per IMU sample.
    RadarEvent,
}

impl WaitStrategy {
    /// The name in the settings file and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Event => "event",
            Self::SpinThenBlock => "spin-then-block",
            Self::TimeTriggered => "time-triggered",
            Self::RadarEvent => "radar-event",
        }
    }
}

/// `[dsp_worker]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DspWorkerSettings {
    /// Which radar service to read.
    pub radar_input: RadarInput,
    /// The radar configuration of the frames (sizes the DSP chain, gives
    /// the frame period).
    pub radar_cfg: PathBuf,
    /// The enhancement network's model file; empty: no network (no
    /// enhanced estimate).
    pub model: PathBuf,
    /// h_i, the radar's height above the ground with the tibia vertical, cm.
    pub mount_height_cm: f32,
    /// τ, the boresight's inclination with the tibia vertical, degrees.
    pub mount_tilt_deg: f32,
    /// IMU samples kept until a radar frame later than them arrives.
    pub imu_queue_capacity: usize,
    /// A frame waits for an IMU sample of its time or later unless the IMU has been
    /// silent this long, ms.
    pub imu_timeout_ms: u64,
    /// ... and never longer than this, ms.
    pub max_frame_hold_ms: u64,
    /// How the worker waits for the next frame.
    pub wait_strategy: WaitStrategy,
    /// The longest poll of `spin-then-block` and `time-triggered`, µs.
    pub spin_us: u64,
    /// How long before the next expected frame `time-triggered` wakes, µs.
    pub wake_before_us: u64,
    /// `[dsp_worker.realtime]`: this process's overrides of `[realtime]`
    /// (`dimrad_ipc::realtime`).
    pub realtime: RealtimeSection,
}

impl Default for DspWorkerSettings {
    fn default() -> Self {
        Self {
            radar_input: RadarInput::Cube,
            radar_cfg: PathBuf::from("config/iwr1642_dimrad.cfg"),
            model: PathBuf::from("config/dimrad_model.json"),
            mount_height_cm: 45.0,
            mount_tilt_deg: -20.0,
            imu_queue_capacity: 256,
            imu_timeout_ms: 50,
            max_frame_hold_ms: 300,
            wait_strategy: WaitStrategy::TimeTriggered,
            spin_us: 200,
            wake_before_us: 500,
            realtime: RealtimeSection::default(),
        }
    }
}

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("[dsp_worker] {key} = {value}: {reason}")]
pub struct InvalidSetting {
    /// The key.
    pub key: &'static str,
    /// Its value as given.
    pub value: String,
    /// The allowed range.
    pub reason: &'static str,
}

impl DspWorkerSettings {
    /// Checks every numeric setting's range.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let invalid = |key, value: String, reason| Err(InvalidSetting { key, value, reason });
        if !(self.mount_height_cm.is_finite() && self.mount_height_cm > 0.0) {
            return invalid(
                "mount_height_cm",
                self.mount_height_cm.to_string(),
                "must be a positive height",
            );
        }
        if !(self.mount_tilt_deg.is_finite() && self.mount_tilt_deg.abs() < 90.0) {
            return invalid(
                "mount_tilt_deg",
                self.mount_tilt_deg.to_string(),
                "must lie between -90 and 90",
            );
        }
        if self.imu_queue_capacity == 0 {
            return invalid("imu_queue_capacity", "0".into(), "must be at least 1");
        }
        if self.max_frame_hold_ms < self.imu_timeout_ms {
            return invalid(
                "max_frame_hold_ms",
                self.max_frame_hold_ms.to_string(),
                "must be at least imu_timeout_ms",
            );
        }
        if self.spin_us > MAX_SPIN_US {
            return invalid(
                "spin_us",
                self.spin_us.to_string(),
                "must be at most 10000 (a longer poll would starve the other processes)",
            );
        }
        if self.wake_before_us > MAX_SPIN_US {
            return invalid(
                "wake_before_us",
                self.wake_before_us.to_string(),
                "must be at most 10000 (a longer poll would starve the other processes)",
            );
        }
        Ok(())
    }
}

/// Upper bound of `spin_us` and `wake_before_us`, µs: a poll is bounded.
const MAX_SPIN_US: u64 = 10_000;

#[cfg(test)]
mod tests {
    use super::*;
    use dimrad_ipc::settings::load_section;

    #[test]
    fn the_shipped_file_states_the_defaults() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/dimrad.toml");
        let shipped: DspWorkerSettings = load_section(&path, "dsp_worker").unwrap();
        assert_eq!(shipped, DspWorkerSettings::default());
        assert!(shipped.validate().is_ok());
    }

    #[test]
    fn errors_name_the_key() {
        let settings = DspWorkerSettings {
            mount_height_cm: -1.0,
            ..DspWorkerSettings::default()
        };
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "[dsp_worker] mount_height_cm = -1: must be a positive height"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dimrad.toml");
        std::fs::write(&path, "[dsp_worker]\nmodel_file = \"x\"\n").unwrap();
        let error = load_section::<DspWorkerSettings>(&path, "dsp_worker").unwrap_err();
        assert!(error.to_string().contains("model_file"), "{error}");
    }
}
