//! One estimate from all frames of an approach (beyond the paper, which
//! judges each frame alone).
//!
//! Each frame's estimate enters with weight 1 / max(r₁, r_full)², r₁ the
//! range of its lower corner: beyond r_full ([`FusionConfig::min_weight_range_m`])
//! corners are placed less accurately by the same angular resolution, and
//! count less. The fused depth and height are the weighted medians of the last
//! [`FusionConfig::window`] estimates, so a few wrong corner pairs cannot pull
//! them away.
//!
//! Measured on the simulator's splits (docs/dimensioning.md): weighting
//! near frames up (r_full = 0.3 m) lost to an equal weighting of all frames
//! within the approach (r_full = 5 m), because the nearest frames are also
//! those where floor clutter just below the radar forms wrong pairs; 5 m is
//! the default.
//!
//! ```
//! use dimrad_dimensioning::fusion::{FusionConfig, WeightedMedianFusion};
//! use dimrad_dimensioning::StairDimensions;
//!
//! let mut fusion = WeightedMedianFusion::new(FusionConfig::default());
//! for depth_cm in [30.0, 31.0, 29.0, 55.0] {
//!     fusion.add(StairDimensions { depth_cm, height_cm: 17.0 }, 2.0);
//! }
//! assert_eq!(fusion.estimate().unwrap().depth_cm, 30.0);
//! ```

use serde::{Deserialize, Serialize};

use crate::StairDimensions;

/// Settings of the fusion over an approach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// Most recent per-frame estimates kept (≈ 6 s at 10 Hz by default).
    pub window: usize,
    /// Lower corners nearer than this count fully; farther ones with
    /// (this / r₁)², m.
    pub min_weight_range_m: f32,
}

impl Default for FusionConfig {
    /// 64 estimates; full weight within 5 m.
    fn default() -> Self {
        Self {
            window: 64,
            min_weight_range_m: 5.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct WeightedEstimate {
    dimensions: StairDimensions,
    weight: f32,
}

/// Weighted-median fusion over a sliding window; allocation-free after
/// construction.
#[derive(Debug, Clone)]
pub struct WeightedMedianFusion {
    config: FusionConfig,
    /// Ring buffer of the window.
    window: Vec<WeightedEstimate>,
    next: usize,
    /// Scratch for sorting one coordinate: (value, weight).
    scratch: Vec<(f32, f32)>,
}

impl WeightedMedianFusion {
    /// A fusion with room for `config.window` estimates (at least 1).
    pub fn new(config: FusionConfig) -> Self {
        let window = config.window.max(1);
        Self {
            config: FusionConfig { window, ..config },
            window: Vec::with_capacity(window),
            next: 0,
            scratch: Vec::with_capacity(window),
        }
    }

    /// Adds one frame's estimate, made from a lower corner at `range_m`.
    pub fn add(&mut self, dimensions: StairDimensions, range_m: f32) {
        let entry = WeightedEstimate {
            dimensions,
            weight: range_m.max(self.config.min_weight_range_m).powi(-2),
        };
        if self.window.len() < self.config.window {
            self.window.push(entry);
        } else {
            self.window[self.next] = entry;
        }
        self.next = (self.next + 1) % self.config.window;
    }

    /// Forgets the approach (a new staircase).
    pub fn clear(&mut self) {
        self.window.clear();
        self.next = 0;
    }

    /// Number of estimates in the window.
    pub fn len(&self) -> usize {
        self.window.len()
    }

    /// Whether no estimate has been added since the last clear.
    pub fn is_empty(&self) -> bool {
        self.window.is_empty()
    }

    /// The fused estimate, `None` before the first frame estimate.
    pub fn estimate(&mut self) -> Option<StairDimensions> {
        if self.window.is_empty() {
            return None;
        }
        let depth_cm = self.weighted_median(|d| d.depth_cm);
        let height_cm = self.weighted_median(|d| d.height_cm);
        Some(StairDimensions {
            depth_cm,
            height_cm,
        })
    }

    /// The smallest value at which the cumulative weight reaches half of the
    /// total.
    fn weighted_median(&mut self, coordinate: impl Fn(&StairDimensions) -> f32) -> f32 {
        self.scratch.clear();
        self.scratch.extend(
            self.window
                .iter()
                .map(|entry| (coordinate(&entry.dimensions), entry.weight)),
        );
        self.scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let half = self.scratch.iter().map(|(_, w)| w).sum::<f32>() / 2.0;
        let mut cumulative = 0.0;
        for &(value, weight) in &self.scratch {
            cumulative += weight;
            if cumulative >= half {
                return value;
            }
        }
        self.scratch[self.scratch.len() - 1].0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims(depth_cm: f32, height_cm: f32) -> StairDimensions {
        StairDimensions {
            depth_cm,
            height_cm,
        }
    }

    #[test]
    fn nearer_estimates_weigh_more() {
        let mut fusion = WeightedMedianFusion::new(FusionConfig {
            min_weight_range_m: 0.3,
            ..FusionConfig::default()
        });
        fusion.add(dims(35.0, 20.0), 3.0);
        fusion.add(dims(34.0, 19.0), 3.0);
        fusion.add(dims(30.0, 17.0), 0.5);
        assert_eq!(fusion.estimate(), Some(dims(30.0, 17.0)));
    }

    #[test]
    fn the_window_slides_and_clear_forgets() {
        let mut fusion = WeightedMedianFusion::new(FusionConfig {
            window: 3,
            ..FusionConfig::default()
        });
        assert_eq!(fusion.estimate(), None);
        for depth in [10.0, 10.0, 10.0, 30.0, 30.0] {
            fusion.add(dims(depth, 15.0), 1.0);
        }
        assert_eq!(fusion.len(), 3);
        assert_eq!(fusion.estimate().unwrap().depth_cm, 30.0);
        fusion.clear();
        assert!(fusion.is_empty());
        assert_eq!(fusion.estimate(), None);
    }
}
