//! The settings of the per-frame chain: the `[dsp]`, `[dimensioning]`,
//! `[imu_filter]` and `[imu_history]` sections of `config/dimrad.toml`.

use dimrad_dimensioning::inclination::ImuFilterConfig;
use dimrad_dimensioning::pipeline::DimensioningConfig;
use dimrad_dsp::DspConfig;
use serde::Deserialize;

/// The shipped `config/dimrad.toml`, the default of every tool.
pub const DEFAULT_SETTINGS: &str = include_str!("../../../config/dimrad.toml");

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

/// The sections of `dimrad.toml` the per-frame chain reads; sections of
/// other processes are left to them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(default)]
pub struct PipelineConfig {
    /// The DSP chain.
    pub dsp: DspConfig,
    /// Corner pairs, standards, fusion.
    pub dimensioning: DimensioningConfig,
    /// The inclination filter and gait-phase detector.
    pub imu_filter: ImuFilterConfig,
    /// The IMU history.
    pub imu_history: ImuHistoryConfig,
}

/// A settings file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct PipelineConfigError {
    /// The file's name.
    pub file: String,
    /// TOML's message: the key, the line, what was expected.
    pub message: String,
}

impl PipelineConfig {
    /// Parses the chain's sections of a `dimrad.toml`; `source` names the
    /// file in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<Self, PipelineConfigError> {
        toml::from_str(text).map_err(|error| PipelineConfigError {
            file: source.to_string(),
            message: error.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_settings_are_the_defaults() {
        let config = PipelineConfig::from_toml(DEFAULT_SETTINGS, "config/dimrad.toml").unwrap();
        assert_eq!(config, PipelineConfig::default());
    }

    #[test]
    fn a_misspelt_key_is_named() {
        let error = PipelineConfig::from_toml("[imu_filter]\ntime_constant = 1.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(error.starts_with("x.toml: "), "{error}");
        assert!(error.contains("time_constant"), "{error}");
    }
}
