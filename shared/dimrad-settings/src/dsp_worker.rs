//! The worker's settings: `[dsp_worker]` of `config/dimrad.toml` (every key
//! and default in docs/running.md), range-checked with the
//! rest of the settings document (`crate::Settings`).

use std::path::PathBuf;

use dimrad_core::settings::{check_positive, check_range, InvalidSetting};
use dimrad_runtime::realtime::RealtimeSection;
use serde::Deserialize;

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
#[serde(try_from = "String")]
pub enum WaitStrategy {
    /// Block in the WaitSet until a frame or an IMU sample is signalled.
    Event,
    /// Block until `wake_before_us` before the next expected frame (the
    /// last frame's publication by its reader plus the frame period; an earlier frame
    /// still wakes the worker), then poll until it has arrived, at most
    /// `wake_before_us + spin_us`, then block as `event`.
    TimeTriggered,
}

/// Strategies the worker does not offer, because they measured no better
/// than the two it has (docs/latency.md compares them).
const WAIT_STRATEGIES_NOT_OFFERED: [&str; 2] = ["spin-then-block", "radar-event"];

impl WaitStrategy {
    /// Every strategy the worker offers.
    pub const ALL: [Self; 2] = [Self::Event, Self::TimeTriggered];

    /// The name in the settings file and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Event => "event",
            Self::TimeTriggered => "time-triggered",
        }
    }
}

impl TryFrom<String> for WaitStrategy {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        if let Some(strategy) = Self::ALL.into_iter().find(|s| s.name() == name) {
            return Ok(strategy);
        }
        let expected = "expected \"event\" or \"time-triggered\"";
        Err(if WAIT_STRATEGIES_NOT_OFFERED.contains(&name.as_str()) {
            format!(
                "wait_strategy \"{name}\" is not offered, it measured no better than these \
                 (docs/latency.md): {expected}"
            )
        } else {
            format!("unknown wait_strategy \"{name}\": {expected}")
        })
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
    /// The longest poll of `time-triggered` past the frame's due time, µs.
    pub spin_us: u64,
    /// How long before the next expected frame `time-triggered` wakes, µs.
    pub wake_before_us: u64,
    /// `[dsp_worker.realtime]`: this process's overrides of `[realtime]`
    /// (`dimrad_runtime::realtime`).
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

/// Upper bound of `spin_us` and `wake_before_us`, µs: a poll is bounded
/// (a longer one would starve the other processes).
pub const MAX_SPIN_US: u64 = 10_000;
/// Most IMU samples queued (at 200 Hz, over 8 minutes).
pub const MAX_IMU_QUEUE: usize = 100_000;
/// Longest IMU timeout and frame hold, ms.
pub const MAX_HOLD_MS: u64 = 10_000;

impl DspWorkerSettings {
    /// Checks every key's range; the error names the key below
    /// `[dsp_worker]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_positive("mount_height_cm", self.mount_height_cm, 500.0)?;
        if self.mount_tilt_deg.is_nan() || self.mount_tilt_deg.abs() >= 90.0 {
            return Err(InvalidSetting::new(
                "mount_tilt_deg",
                self.mount_tilt_deg,
                "more than -90 and less than 90",
            ));
        }
        check_range(
            "imu_queue_capacity",
            self.imu_queue_capacity,
            1,
            MAX_IMU_QUEUE,
        )?;
        check_range("imu_timeout_ms", self.imu_timeout_ms, 1, MAX_HOLD_MS)?;
        check_range(
            "max_frame_hold_ms",
            self.max_frame_hold_ms,
            self.imu_timeout_ms,
            MAX_HOLD_MS,
        )?;
        check_range("spin_us", self.spin_us, 0, MAX_SPIN_US)?;
        check_range("wake_before_us", self.wake_before_us, 0, MAX_SPIN_US)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_keys_are_named() {
        assert!(DspWorkerSettings::default().validate().is_ok());
        let settings = DspWorkerSettings {
            mount_height_cm: -1.0,
            ..DspWorkerSettings::default()
        };
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "mount_height_cm = -1: expected more than 0, at most 500"
        );
        let settings = DspWorkerSettings {
            imu_timeout_ms: 0,
            ..DspWorkerSettings::default()
        };
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "imu_timeout_ms = 0: expected 1 to 10000"
        );
    }

    #[test]
    fn a_wait_strategy_not_offered_is_named_with_the_one_to_use() {
        for strategy in WaitStrategy::ALL {
            assert_eq!(
                WaitStrategy::try_from(strategy.name().to_owned()),
                Ok(strategy)
            );
        }
        let error = WaitStrategy::try_from("radar-event".to_owned()).unwrap_err();
        assert!(error.contains("\"radar-event\" is not offered"), "{error}");
        assert!(
            error.ends_with("expected \"event\" or \"time-triggered\""),
            "{error}"
        );
        let error = WaitStrategy::try_from("spin-then-block".to_owned()).unwrap_err();
        assert!(
            error.contains("\"spin-then-block\" is not offered"),
            "{error}"
        );
        let error = WaitStrategy::try_from("busy".to_owned()).unwrap_err();
        assert_eq!(
            error,
            "unknown wait_strategy \"busy\": expected \"event\" or \"time-triggered\""
        );
    }
}
