//! Range checks of the dimensioning settings (`[dimensioning]`,
//! `[dimensioning.standards]`, `[dimensioning.staircase]`,
//! `[dimensioning.tracking]` and `[imu_filter]`
//! of `config/dimrad.toml`), run before anything is sized from them; each
//! error names the key below its section.

use dimrad_core::settings::{check_order, check_positive, check_range, InvalidSetting};

use crate::corners::StairStandards;
use crate::inclination::ImuFilterConfig;
use crate::pipeline::DimensioningConfig;
use crate::staircase::StaircaseConfig;
use crate::tracking::TrackingConfig;

/// Most targets of a frame considered as corners.
pub const MAX_CORNER_TARGETS: usize = 4096;
/// Most frame estimates a track keeps (at 10 frames/s, about 17 minutes).
pub const MAX_TRACK_WINDOW: usize = 10_000;
/// Largest tread depth or riser height of the standards box, cm.
pub const MAX_STAIR_CM: f32 = 200.0;

impl DimensioningConfig {
    /// Checks every key's range; the error names the key below
    /// `[dimensioning]` (`tracking.window`, ...).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_positive("max_targets", self.max_targets, MAX_CORNER_TARGETS)?;
        check_range("min_risers_per_frame", self.min_risers_per_frame, 2, 64)?;
        self.standards
            .validate()
            .map_err(|error| error.within("standards"))?;
        self.staircase
            .validate()
            .map_err(|error| error.within("staircase"))?;
        self.tracking
            .validate()
            .map_err(|error| error.within("tracking"))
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

impl StaircaseConfig {
    /// Ranges and tolerances positive and finite, each minimum at most its
    /// maximum, the blend prior's weight 0 to 100 targets.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("min_range_m", self.min_range_m, 0.0, 10.0)?;
        for (key, value) in [
            ("search_depth_min_cm", self.search_depth_min_cm),
            ("search_depth_max_cm", self.search_depth_max_cm),
            ("depth_prior_min_cm", self.depth_prior_min_cm),
            ("depth_prior_max_cm", self.depth_prior_max_cm),
            ("height_prior_min_cm", self.height_prior_min_cm),
            ("height_prior_max_cm", self.height_prior_max_cm),
            ("prior_softness_cm", self.prior_softness_cm),
            ("riser_tolerance_cm", self.riser_tolerance_cm),
            ("height_tolerance_cm", self.height_tolerance_cm),
        ] {
            check_positive(key, value, MAX_STAIR_CM)?;
        }
        check_order(
            "search_depth_min_cm",
            self.search_depth_min_cm,
            "search_depth_max_cm",
            self.search_depth_max_cm,
        )?;
        check_order(
            "depth_prior_min_cm",
            self.depth_prior_min_cm,
            "depth_prior_max_cm",
            self.depth_prior_max_cm,
        )?;
        check_order(
            "height_prior_min_cm",
            self.height_prior_min_cm,
            "height_prior_max_cm",
            self.height_prior_max_cm,
        )?;
        check_range("blend_prior_weight", self.blend_prior_weight, 0.0, 100.0)
    }
}

impl TrackingConfig {
    /// A window of 1 to 10000 estimates, positive σ floors and gates, frame
    /// counts of 1 to 10000, a confirmation probability of 0 to 1.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("window", self.window, 1, MAX_TRACK_WINDOW)?;
        check_positive("correlation_frames", self.correlation_frames, 1000.0)?;
        check_positive("inclination_sigma_deg", self.inclination_sigma_deg, 90.0)?;
        check_positive("distance_floor_sigma_m", self.distance_floor_sigma_m, 10.0)?;
        check_positive("step_sigma_m", self.step_sigma_m, 10.0)?;
        check_positive("odometry_sigma_per_m", self.odometry_sigma_per_m, 1.0)?;
        check_positive("disagreement_sigmas", self.disagreement_sigmas, 1000.0)?;
        check_range(
            "new_track_after_frames",
            self.new_track_after_frames,
            1,
            10_000,
        )?;
        check_range("lost_after_frames", self.lost_after_frames, 1, 10_000)?;
        check_range(
            "confirmed_probability",
            self.confirmed_probability,
            0.0,
            1.0,
        )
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
    fn a_track_window_that_would_exhaust_memory_is_refused() {
        let mut config = DimensioningConfig::default();
        config.tracking.window = 1_000_000_000;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "tracking.window = 1000000000: expected 1 to 10000"
        );
        config.tracking.window = 0;
        assert!(config.validate().is_err());
    }

    #[test]
    fn a_confirmation_probability_outside_0_to_1_is_refused() {
        let mut config = DimensioningConfig::default();
        config.tracking.confirmed_probability = 1.5;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "tracking.confirmed_probability = 1.5: expected 0 to 1"
        );
        config.tracking.confirmed_probability = f32::NAN;
        assert!(config.validate().is_err());
    }

    #[test]
    fn a_prior_minimum_above_its_maximum_is_refused() {
        let mut config = DimensioningConfig::default();
        config.staircase.height_prior_min_cm = 30.0;
        assert_eq!(
            config.validate().unwrap_err().key,
            "staircase.height_prior_min_cm"
        );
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
