//! The per-frame dimensioning chain that the live worker and `dimrad replay`
//! share: targets and γ in, corner pair, initial, enhanced and fused
//! estimates out.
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
//! let estimate = dimensioner.process(&[seen(1.2, -0.27), seen(1.5, -0.10)], gamma_rad);
//! let initial = estimate.initial.unwrap();
//! assert!((initial.depth_cm - 30.0).abs() < 0.01 && (initial.height_cm - 17.0).abs() < 0.01);
//! assert_eq!(estimate.enhanced, None, "no network loaded");
//! assert_eq!(estimate.fused, estimate.initial);
//! ```

use dimrad_core::geometry::RadarTarget;
use serde::{Deserialize, Serialize};

use crate::corners::{correct, find_corner_pair, Corner, CornerPair, StairStandards};
use crate::fusion::{FusionConfig, FusionSource, WeightedMedianFusion};
use crate::network::{features, EnhancementNetwork, Features};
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
    /// Fusion over an approach.
    pub fusion: FusionConfig,
    /// Most targets of a frame considered as corners (strongest first).
    pub max_targets: usize,
}

impl Default for DimensioningConfig {
    /// The paper's standards, the default fusion, 32 targets.
    fn default() -> Self {
        Self {
            standards: StairStandards::default(),
            fusion: FusionConfig::default(),
            max_targets: 32,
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
    /// The fusion of this approach's estimates so far (of the initial or the
    /// enhanced ones: [`FusionConfig::source`]).
    pub fused: Option<StairDimensions>,
}

/// The per-frame dimensioning chain; every buffer is reserved at
/// construction.
#[derive(Debug, Clone)]
pub struct Dimensioner {
    config: DimensioningConfig,
    mount: Mount,
    network: Option<EnhancementNetwork>,
    fusion: WeightedMedianFusion,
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
            fusion: WeightedMedianFusion::new(config.fusion),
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

    /// Starts a new approach: the fused estimate forgets earlier frames.
    pub fn start_approach(&mut self) {
        self.fusion.clear();
    }

    /// Runs one frame: `targets` strongest first, in the chip frame; γ at
    /// the frame's acquisition time.
    pub fn process(&mut self, targets: &[RadarTarget], gamma_rad: f32) -> FrameEstimate {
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
        let fused_input = match self.config.fusion.source {
            FusionSource::Initial => initial,
            FusionSource::Enhanced => enhanced.or(initial),
        };
        if let (Some(pair), Some(estimate)) = (pair, fused_input) {
            self.fusion.add(estimate, pair.lower.range_m);
        }
        FrameEstimate {
            gamma_rad,
            radar_height_cm,
            pair,
            features,
            initial,
            enhanced,
            fused: self.fusion.estimate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let estimate = dimensioner.process(&[floor, floor], -0.35);
        assert_eq!(estimate.pair, None);
        assert_eq!(estimate.initial, None);
        assert_eq!(estimate.fused, None);
    }
}
