//! The per-frame dimensioning chain that the live worker and `dimrad replay`
//! share: targets and γ in; the corner pair with its initial and enhanced
//! estimates, the staircase fit, and the tracked (fused) staircase out.
//!
//! ```
//! use dimrad_core::geometry::RadarTarget;
//! use dimrad_dimensioning::pipeline::{Dimensioner, DimensioningConfig, Mount};
//!
//! let mount = Mount { height_cm: 45.0, tilt_rad: (-20f32).to_radians() };
//! let mut dimensioner = Dimensioner::new(DimensioningConfig::default(), mount, None);
//! let gamma_rad = (-25f32).to_radians();
//! let seen = |x: f32, y: f32| RadarTarget {
//!     range_m: x.hypot(y),
//!     angle_rad: y.atan2(x) - gamma_rad,
//!     power_db: 30.0,
//!     snr_db: 20.0,
//! };
//! let h_r = mount.radar_height_cm(gamma_rad) / 100.0;
//! // Three risers 30 cm apart and 17 cm high, each seen midway up its span.
//! let targets = [seen(1.2, 0.085 - h_r), seen(1.5, 0.255 - h_r), seen(1.8, 0.425 - h_r)];
//! let estimate = dimensioner.process(&targets, gamma_rad, None);
//! let initial = estimate.initial.unwrap();
//! assert!((initial.depth_cm - 30.0).abs() < 0.01 && (initial.height_cm - 17.0).abs() < 0.01);
//! assert_eq!(estimate.enhanced, None, "no network loaded");
//! let fit = estimate.staircase.unwrap();
//! assert!((fit.first_riser_x_m - 1.2).abs() < 0.01 && fit.risers == 3);
//! assert_eq!(estimate.track, None, "one frame is no track yet");
//! let estimate = dimensioner.process(&targets, gamma_rad, None);
//! let track = estimate.track.unwrap();
//! assert!(track.measured && (track.dimensions.height_cm - 17.0).abs() < 0.1);
//! assert_eq!(estimate.fused, Some(track.dimensions));
//! ```

use dimrad_core::geometry::RadarTarget;
use serde::{Deserialize, Serialize};

use crate::corners::{correct, find_corner_pair, Corner, CornerPair, StairStandards};
use crate::network::{features, EnhancementNetwork, Features};
use crate::odometry::Odometry;
use crate::staircase::{StaircaseConfig, StaircaseFit, StaircaseFitter};
use crate::tracking::{StaircaseTracker, TrackedStaircase, TrackingConfig};
use crate::StairDimensions;

/// How the radar sits on the tibia (a recording's `meta.toml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// h_i: radar height above the ground with the tibia vertical, cm.
    pub height_cm: f32,
    /// τ: boresight inclination with the tibia vertical, rad (−20° default).
    pub tilt_rad: f32,
}

impl Mount {
    /// h_r = h_i · cos(γ − τ): the radar's height at inclination γ, cm.
    pub fn radar_height_cm(&self, gamma_rad: f32) -> f32 {
        self.height_cm * (gamma_rad - self.tilt_rad).cos()
    }
}

/// Settings of the dimensioning chain (the `[dimensioning]` section of
/// `config/dimrad.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DimensioningConfig {
    /// The box a corner pair must fall in.
    pub standards: StairStandards,
    /// The staircase estimator.
    pub staircase: StaircaseConfig,
    /// The tracker over an approach.
    pub tracking: TrackingConfig,
    /// Most targets of a frame considered as corners (strongest first).
    pub max_targets: usize,
    /// Whether a frame's staircase fit takes the track's first riser once
    /// the track confirms it (false: the frame's own choice, as the fit
    /// alone makes it).
    pub fit_follows_track: bool,
    /// Fewest risers a frame's staircase fit must see to be the frame's
    /// own estimate (`staircase`); fits of fewer still feed the tracker.
    /// With two risers the height is the difference of two merged peaks,
    /// each anywhere up its riser's span, and no third riser checks it.
    pub min_risers_per_frame: u32,
}

impl Default for DimensioningConfig {
    /// The paper's standards, the default estimator and tracker, 32
    /// targets, the fit following the track, a frame's own estimate from
    /// three risers on.
    fn default() -> Self {
        Self {
            standards: StairStandards::default(),
            staircase: StaircaseConfig::default(),
            tracking: TrackingConfig::default(),
            max_targets: 32,
            fit_follows_track: true,
            min_risers_per_frame: 3,
        }
    }
}

/// What the chain made of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameEstimate {
    /// γ used, rad.
    pub gamma_rad: f32,
    /// h_r at this γ, cm.
    pub radar_height_cm: f32,
    /// The corner pair, when one qualified.
    pub pair: Option<CornerPair>,
    /// The network's inputs for that pair.
    pub features: Option<Features>,
    /// Depth and height from the pair's geometry.
    pub initial: Option<StairDimensions>,
    /// The network-corrected estimate (`None` without a network).
    pub enhanced: Option<StairDimensions>,
    /// The staircase model fitted to this frame's targets; once the
    /// track's first riser is confirmed, with that riser as the first
    /// (when it gives a fit); `None` when it sees fewer than
    /// [`DimensioningConfig::min_risers_per_frame`] risers.
    pub staircase: Option<StaircaseFit>,
    /// The tracked staircase after this frame.
    pub track: Option<TrackedStaircase>,
    /// The tracked depth and height (`track`'s dimensions).
    pub fused: Option<StairDimensions>,
}

/// The per-frame dimensioning chain; every buffer is reserved at
/// construction.
#[derive(Debug, Clone)]
pub struct Dimensioner {
    config: DimensioningConfig,
    mount: Mount,
    network: Option<EnhancementNetwork>,
    fitter: StaircaseFitter,
    tracker: StaircaseTracker,
    corners: Vec<Corner>,
}

impl Dimensioner {
    /// A chain for one mount, with an optional enhancement network.
    pub fn new(
        config: DimensioningConfig,
        mount: Mount,
        network: Option<EnhancementNetwork>,
    ) -> Self {
        Self {
            config,
            mount,
            network,
            fitter: StaircaseFitter::new(config.staircase, config.max_targets),
            tracker: StaircaseTracker::new(config.tracking),
            corners: Vec::with_capacity(config.max_targets),
        }
    }

    /// The mount in use.
    pub fn mount(&self) -> Mount {
        self.mount
    }

    /// Whether an enhancement network is loaded.
    pub fn has_network(&self) -> bool {
        self.network.is_some()
    }

    /// The tracker, whose state a running worker saves.
    pub fn tracker(&self) -> &StaircaseTracker {
        &self.tracker
    }

    /// The tracker, to restore a saved state into.
    pub fn tracker_mut(&mut self) -> &mut StaircaseTracker {
        &mut self.tracker
    }

    /// Starts a new approach: the track forgets earlier frames.
    pub fn start_approach(&mut self) {
        self.tracker.clear();
    }

    /// Runs one frame: `targets` strongest first, in the chip frame; γ and
    /// the radar's advance over the ground ([`crate::odometry`], `None`
    /// when unknown) at the frame's acquisition time.
    pub fn process(
        &mut self,
        targets: &[RadarTarget],
        gamma_rad: f32,
        odometry: Option<Odometry>,
    ) -> FrameEstimate {
        let radar_height_cm = self.mount.radar_height_cm(gamma_rad);
        self.corners.clear();
        self.corners.extend(
            targets
                .iter()
                .take(self.config.max_targets)
                .map(|target| correct(target, gamma_rad)),
        );
        let pair = find_corner_pair(&self.corners, &self.config.standards);
        let features = pair.map(|pair| features(&pair, radar_height_cm, gamma_rad));
        let initial = pair.map(|pair| pair.dimensions);
        let enhanced = match (&self.network, features, initial) {
            (Some(network), Some(features), Some(initial)) => {
                Some(network.enhance(&features, initial))
            }
            _ => None,
        };
        let own_fit = self.fitter.fit(&self.corners, radar_height_cm);
        // Which riser is the first one, many frames' votes tell better than
        // one frame's: once the track's riser is confirmed, the frame's fit
        // takes it (its own choice is wrong in about a quarter of the fits),
        // and so do the track's depth and height. The track's riser votes
        // come from the frames' own choices.
        let (track, followed) = if self.config.fit_follows_track {
            let fitter = &mut self.fitter;
            let mut followed = None;
            let track =
                self.tracker
                    .update_following(own_fit.as_ref(), odometry, |first_riser_x_m| {
                        followed = fitter.refit_from_riser(first_riser_x_m);
                        followed
                    });
            (track, followed)
        } else {
            (self.tracker.update(own_fit.as_ref(), odometry), None)
        };
        let staircase = match track {
            Some(track) if track.measured && track.distance_confirmed => followed.or(own_fit),
            _ => own_fit,
        }
        .filter(|fit| fit.risers >= self.config.min_risers_per_frame);
        FrameEstimate {
            gamma_rad,
            radar_height_cm,
            pair,
            features,
            initial,
            enhanced,
            staircase,
            track,
            fused: track.map(|track| track.dimensions),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A target at (x, y) in the radar frame, seen at γ = 0.
    fn target_at(x_m: f32, y_m: f32) -> RadarTarget {
        RadarTarget {
            range_m: x_m.hypot(y_m),
            angle_rad: y_m.atan2(x_m),
            power_db: 40.0,
            snr_db: 20.0,
        }
    }

    #[test]
    fn once_the_track_s_riser_is_confirmed_the_frame_s_fit_takes_it() {
        // Four risers 28 × 17 cm from 1.5 m, seen from 60 cm above the
        // floor, each one peak at `up` of its span.
        let mount = Mount {
            height_cm: 60.0,
            tilt_rad: 0.0,
        };
        let flight = |up: [f32; 4]| -> Vec<RadarTarget> {
            (0..4)
                .map(|k| target_at(1.5 + k as f32 * 0.28, -0.6 + (k as f32 + up[k]) * 0.17))
                .collect()
        };
        // The first riser's peak pulled below the floor line by its
        // nosing's floor image, the second's down to its concave corner:
        // alone, the frame takes the second riser for the first.
        let sunk = flight([-0.6, 0.0, 0.5, 0.5]);
        let corners: Vec<Corner> = sunk.iter().map(|t| correct(t, 0.0)).collect();
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 16);
        let alone = fitter.fit(&corners, 60.0).unwrap();
        assert!((alone.first_riser_x_m - 1.78).abs() < 0.01, "{alone:?}");

        let mut dimensioner = Dimensioner::new(DimensioningConfig::default(), mount, None);
        for _ in 0..3 {
            dimensioner.process(&flight([0.5; 4]), 0.0, None);
        }
        let estimate = dimensioner.process(&sunk, 0.0, None);
        let track = estimate.track.unwrap();
        assert!(track.distance_confirmed && track.measured, "{track:?}");
        assert!((track.first_riser_x_m - 1.5).abs() < 0.01, "{track:?}");
        let fit = estimate.staircase.unwrap();
        assert!((fit.first_riser_x_m - 1.5).abs() < 0.01, "{fit:?}");
        assert_eq!(fit.risers, 4);
        assert!(
            (fit.dimensions.height_cm - 17.0).abs() < (alone.dimensions.height_cm - 17.0).abs(),
            "{fit:?} against {alone:?}"
        );

        // Switched off, the frame keeps its own choice.
        let config = DimensioningConfig {
            fit_follows_track: false,
            ..DimensioningConfig::default()
        };
        let mut dimensioner = Dimensioner::new(config, mount, None);
        for _ in 0..3 {
            dimensioner.process(&flight([0.5; 4]), 0.0, None);
        }
        let estimate = dimensioner.process(&sunk, 0.0, None);
        assert_eq!(estimate.staircase, Some(alone));
        assert!((estimate.track.unwrap().first_riser_x_m - 1.5).abs() < 0.01);
    }

    #[test]
    fn a_fit_of_two_risers_feeds_the_track_but_is_no_frame_estimate() {
        let mount = Mount {
            height_cm: 60.0,
            tilt_rad: 0.0,
        };
        let flight = |risers: usize| -> Vec<RadarTarget> {
            (0..risers)
                .map(|k| target_at(1.5 + k as f32 * 0.28, -0.6 + (k as f32 + 0.5) * 0.17))
                .collect()
        };
        let mut dimensioner = Dimensioner::new(DimensioningConfig::default(), mount, None);
        let mut estimate = dimensioner.process(&flight(2), 0.0, None);
        assert_eq!(estimate.staircase, None);
        estimate = dimensioner.process(&flight(2), 0.0, None);
        assert_eq!(estimate.staircase, None);
        // The two fits made the track.
        let track = estimate.track.expect("a track of two-riser fits");
        assert!((track.dimensions.height_cm - 17.0).abs() < 0.1, "{track:?}");
        let estimate = dimensioner.process(&flight(3), 0.0, None);
        assert_eq!(estimate.staircase.map(|fit| fit.risers), Some(3));

        // With the setting at 2, the two-riser fit is the frame's estimate.
        let config = DimensioningConfig {
            min_risers_per_frame: 2,
            ..DimensioningConfig::default()
        };
        let mut dimensioner = Dimensioner::new(config, mount, None);
        let estimate = dimensioner.process(&flight(2), 0.0, None);
        assert_eq!(estimate.staircase.map(|fit| fit.risers), Some(2));
    }

    #[test]
    fn radar_height_follows_the_tibia_inclination() {
        let mount = Mount {
            height_cm: 45.0,
            tilt_rad: (-20f32).to_radians(),
        };
        assert!((mount.radar_height_cm(mount.tilt_rad) - 45.0).abs() < 1e-5);
        let tilted = mount.radar_height_cm((-50f32).to_radians());
        assert!((tilted - 45.0 * 30f32.to_radians().cos()).abs() < 1e-4);
    }

    #[test]
    fn a_frame_without_stairs_has_no_estimate_and_keeps_the_fused_one() {
        let mount = Mount {
            height_cm: 45.0,
            tilt_rad: (-20f32).to_radians(),
        };
        let mut dimensioner = Dimensioner::new(DimensioningConfig::default(), mount, None);
        let floor = RadarTarget {
            range_m: 1.3,
            angle_rad: -0.1,
            power_db: 30.0,
            snr_db: 15.0,
        };
        let estimate = dimensioner.process(&[floor, floor], -0.35, None);
        assert_eq!(estimate.pair, None);
        assert_eq!(estimate.initial, None);
        assert_eq!(estimate.fused, None);
    }
}
