//! Range checks of the dimensioning settings (`[dimensioning]`,
//! `[dimensioning.standards]`, `[dimensioning.fusion]` and `[imu_filter]`
//! of `config/dimrad.toml`), run before anything is sized from them; each
//! error names the key below its section.

use dimrad_core::settings::{check_order, check_positive, check_range, InvalidSetting};

use crate::corners::StairStandards;
use crate::fusion::FusionConfig;
use crate::inclination::ImuFilterConfig;
use crate::pipeline::DimensioningConfig;

/// Most targets of a frame considered as corners.
pub const MAX_CORNER_TARGETS: usize = 4096;
/// Most frame estimates fused (at 10 frames/s, about 17 minutes).
pub const MAX_FUSION_WINDOW: usize = 10_000;
/// Largest tread depth or riser height of the standards box, cm.
pub const MAX_STAIR_CM: f32 = 200.0;

impl DimensioningConfig {
    /// Checks every key's range; the error names the key below
    /// `[dimensioning]` (`fusion.window`, ...).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_positive("max_targets", self.max_targets, MAX_CORNER_TARGETS)?;
        self.standards
            .validate()
            .map_err(|error| error.within("standards"))?;
        self.fusion
            .validate()
            .map_err(|error| error.within("fusion"))
    }
}

impl StairStandards {
    /// Each bound in 0 to 200 cm, each minimum at most its maximum.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("depth_min_cm", self.depth_min_cm, 0.0, MAX_STAIR_CM)?;
        check_range("depth_max_cm", self.depth_max_cm, 0.0, MAX_STAIR_CM)?;
        check_range("height_min_cm", self.height_min_cm, 0.0, MAX_STAIR_CM)?;
        check_range("height_max_cm", self.height_max_cm, 0.0, MAX_STAIR_CM)?;
        check_order(
            "depth_min_cm",
            self.depth_min_cm,
            "depth_max_cm",
            self.depth_max_cm,
        )?;
        check_order(
            "height_min_cm",
            self.height_min_cm,
            "height_max_cm",
            self.height_max_cm,
        )
    }
}

impl FusionConfig {
    /// A window of 1 to 10000 estimates, a positive weighting range, a
    /// bandwidth of 0 to 100 cm.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("window", self.window, 1, MAX_FUSION_WINDOW)?;
        check_positive("min_weight_range_m", self.min_weight_range_m, 1000.0)?;
        check_range("mode_bandwidth_cm", self.mode_bandwidth_cm, 0.0, 100.0)
    }
}

impl ImuFilterConfig {
    /// Positive, finite time constants, bands and rates; the swing exit
    /// rate at most the entry rate (the hysteresis).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_positive("time_constant_s", self.time_constant_s, 100.0)?;
        check_positive("accel_trust_band_mps2", self.accel_trust_band_mps2, 100.0)?;
        check_positive("rest_rate_radps", self.rest_rate_radps, 100.0)?;
        check_positive("rest_accel_band_mps2", self.rest_accel_band_mps2, 100.0)?;
        check_positive("rest_min_duration_s", self.rest_min_duration_s, 3600.0)?;
        check_positive("swing_enter_rate_radps", self.swing_enter_rate_radps, 100.0)?;
        check_positive("swing_exit_rate_radps", self.swing_exit_rate_radps, 100.0)?;
        check_order(
            "swing_exit_rate_radps",
            self.swing_exit_rate_radps,
            "swing_enter_rate_radps",
            self.swing_enter_rate_radps,
        )?;
        check_positive("max_gap_s", self.max_gap_s, 60.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_in_range() {
        DimensioningConfig::default().validate().unwrap();
        ImuFilterConfig::default().validate().unwrap();
    }

    #[test]
    fn a_fusion_window_that_would_exhaust_memory_is_refused() {
        let mut config = DimensioningConfig::default();
        config.fusion.window = 1_000_000_000;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "fusion.window = 1000000000: expected 1 to 10000"
        );
        config.fusion.window = 0;
        assert!(config.validate().is_err());
    }

    #[test]
    fn a_depth_minimum_above_its_maximum_is_refused() {
        let mut config = DimensioningConfig::default();
        config.standards.depth_min_cm = 40.0;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "standards.depth_min_cm = 40: expected at most depth_max_cm (35)"
        );
    }

    #[test]
    fn a_time_constant_of_zero_or_below_is_refused() {
        for time_constant_s in [0.0, -1.0, f32::NAN] {
            let config = ImuFilterConfig {
                time_constant_s,
                ..ImuFilterConfig::default()
            };
            assert_eq!(config.validate().unwrap_err().key, "time_constant_s");
        }
    }
}
