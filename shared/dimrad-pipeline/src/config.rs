//! The settings of the per-frame chain: the `[dsp]`, `[dimensioning]`,
//! `[imu_filter]` and `[imu_history]` sections of `config/dimrad.toml`.

use dimrad_core::settings::{check_positive, InvalidSetting};
use dimrad_dimensioning::inclination::ImuFilterConfig;
use dimrad_dimensioning::pipeline::DimensioningConfig;
use dimrad_dsp::DspConfig;
use serde::Deserialize;

/// How much IMU history the chain keeps and how old it may be.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuHistoryConfig {
    /// Estimates kept (at 200 Hz, 1024 ≈ 5 s).
    pub capacity: usize,
    /// A radar frame later than the newest IMU sample by more than this
    /// has no valid γ (the frame is flagged, never given a stale γ), s.
    pub stale_after_s: f64,
}

impl Default for ImuHistoryConfig {
    /// 1024 estimates; stale after 50 ms (10 samples at 200 Hz).
    fn default() -> Self {
        Self {
            capacity: 1024,
            stale_after_s: 0.05,
        }
    }
}

/// Most IMU estimates kept (at 200 Hz, over 8 minutes).
pub const MAX_IMU_HISTORY: usize = 100_000;

impl ImuHistoryConfig {
    /// A capacity of 1 to 100000 estimates; staleness above 0, at most 10 s.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_positive("capacity", self.capacity, MAX_IMU_HISTORY)?;
        check_positive("stale_after_s", self.stale_after_s, 10.0)
    }
}

/// The sections of `dimrad.toml` the per-frame chain reads (taken from the
/// settings document of `dimrad-settings`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PipelineConfig {
    /// The DSP chain.
    pub dsp: DspConfig,
    /// Corner pairs, standards, the staircase estimator and the tracker.
    pub dimensioning: DimensioningConfig,
    /// The inclination filter and gait-phase detector.
    pub imu_filter: ImuFilterConfig,
    /// The IMU history.
    pub imu_history: ImuHistoryConfig,
}

impl PipelineConfig {
    /// Checks every key's range; the error names the key from the top of
    /// the file (`dimensioning.tracking.window`, ...).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.dsp.validate().map_err(|e| e.within("dsp"))?;
        self.dimensioning
            .validate()
            .map_err(|e| e.within("dimensioning"))?;
        self.imu_filter
            .validate()
            .map_err(|e| e.within("imu_filter"))?;
        self.imu_history
            .validate()
            .map_err(|e| e.within("imu_history"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_in_range() {
        PipelineConfig::default().validate().unwrap();
    }

    #[test]
    fn an_imu_history_too_large_for_memory_is_refused_with_its_key() {
        let mut config = PipelineConfig::default();
        config.imu_history.capacity = 10_000_000_000;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "imu_history.capacity = 10000000000: expected more than 0, at most 100000"
        );
    }
}
