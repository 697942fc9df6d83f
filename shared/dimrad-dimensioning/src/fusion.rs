//! One estimate from all frames of an approach (beyond the paper, which
//! judges each frame alone).
//!
//! Each frame's estimate enters with weight 1 / max(r₁, r_full)², r₁ the
//! range of its lower corner: beyond r_full ([`FusionConfig::min_weight_range_m`])
//! corners are placed less accurately by the same angular resolution, and
//! count less. The fused depth and height are the weighted medians of the last
//! [`FusionConfig::window`] estimates, so a few wrong corner pairs cannot pull
//! them away; from the median, a mean shift with a flat kernel of
//! ±[`FusionConfig::mode_bandwidth_cm`] moves each to the densest cluster of
//! estimates near it (the mean of the estimates within the bandwidth, until
//! it settles), which averages the frames that agree instead of picking one.
//!
//! Which per-frame estimate is fused is [`FusionConfig::source`]: by
//! default the initial (geometric) one. The network lowers each frame's
//! error by pulling it toward what training staircases looked like, a pull
//! that is the same in every frame of an approach and so survives the
//! median; the geometric estimates' errors vary from frame to frame and
//! largely cancel (docs/dimensioning.md has the measurements).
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
//! for depth_cm in [30.0, 31.0, 29.0, 55.0, 30.5] {
//!     fusion.add(StairDimensions { depth_cm, height_cm: 17.0 }, 2.0);
//! }
//! // The median is 30.5; the estimates within ±2 cm of it average 30.125,
//! // and the wrong pair at 55 cm counts for nothing.
//! assert_eq!(fusion.estimate().unwrap().depth_cm, 30.125);
//! ```

use serde::{Deserialize, Serialize};

use crate::StairDimensions;

/// Which per-frame estimate the fusion takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FusionSource {
    /// The geometric estimate from the corner pair.
    #[default]
    Initial,
    /// The network's estimate (the initial one when no network is loaded).
    Enhanced,
}

/// Settings of the fusion over an approach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// Which per-frame estimate is fused.
    pub source: FusionSource,
    /// Most recent per-frame estimates kept (≈ 6 s at 10 Hz by default).
    pub window: usize,
    /// Lower corners nearer than this count fully; farther ones with
    /// (this / r₁)², m.
    pub min_weight_range_m: f32,
    /// Half width of the mean shift's window around the median, cm; 0 keeps
    /// the plain weighted median.
    pub mode_bandwidth_cm: f32,
}

impl Default for FusionConfig {
    /// The initial estimates; 64 of them; full weight within 5 m; a mean
    /// shift of ±2 cm.
    fn default() -> Self {
        Self {
            source: FusionSource::Initial,
            window: 64,
            min_weight_range_m: 5.0,
            mode_bandwidth_cm: 2.0,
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
        let depth_cm = self.fuse(|d| d.depth_cm);
        let height_cm = self.fuse(|d| d.height_cm);
        Some(StairDimensions {
            depth_cm,
            height_cm,
        })
    }

    /// One coordinate: the weighted median, refined by the mean shift.
    fn fuse(&mut self, coordinate: impl Fn(&StairDimensions) -> f32) -> f32 {
        self.scratch.clear();
        self.scratch.extend(
            self.window
                .iter()
                .map(|entry| (coordinate(&entry.dimensions), entry.weight)),
        );
        self.scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let median = weighted_median(&self.scratch);
        mean_shift(&self.scratch, median, self.config.mode_bandwidth_cm)
    }
}

/// The value at which the cumulative weight of the sorted `(value, weight)`
/// pairs reaches half of the total; midway between two values when it
/// reaches exactly half at the first of them (an even count of equal
/// weights).
fn weighted_median(sorted: &[(f32, f32)]) -> f32 {
    let total: f32 = sorted.iter().map(|(_, weight)| weight).sum();
    let half = total / 2.0;
    let mut cumulative = 0.0;
    for (index, &(value, weight)) in sorted.iter().enumerate() {
        cumulative += weight;
        if cumulative >= half {
            let exactly_half = (cumulative - half).abs() <= total * 1e-6;
            return match sorted.get(index + 1) {
                Some(&(next, _)) if exactly_half => (value + next) / 2.0,
                _ => value,
            };
        }
    }
    sorted[sorted.len() - 1].0
}

/// Most mean-shift steps; each moves the centre to the weighted mean of the
/// values within the bandwidth, and a move under 0.01 cm ends it sooner.
const MEAN_SHIFT_STEPS: usize = 10;

/// From `start`, the weighted mean of the values within ±`bandwidth_cm`,
/// repeated (a flat-kernel mean shift); `start` itself without a
/// bandwidth.
fn mean_shift(values: &[(f32, f32)], start: f32, bandwidth_cm: f32) -> f32 {
    let mut centre = start;
    if bandwidth_cm <= 0.0 {
        return centre;
    }
    for _ in 0..MEAN_SHIFT_STEPS {
        // Offsets from the centre keep a cluster of equal values exact.
        let (offset_sum, weight) = values
            .iter()
            .filter(|(value, _)| (value - centre).abs() <= bandwidth_cm)
            .fold((0.0, 0.0), |(sum, total), &(value, weight)| {
                (sum + (value - centre) * weight, total + weight)
            });
        if weight <= 0.0 {
            break;
        }
        let moved = centre + offset_sum / weight;
        let done = (moved - centre).abs() < 0.01;
        centre = moved;
        if done {
            break;
        }
    }
    centre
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
            mode_bandwidth_cm: 0.0,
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

    #[test]
    fn an_even_count_of_equal_weights_takes_the_middle_of_the_two_medians() {
        let sorted = [(10.0, 1.0), (12.0, 1.0), (20.0, 1.0), (30.0, 1.0)];
        assert_eq!(weighted_median(&sorted), 16.0);
        assert_eq!(weighted_median(&sorted[..3]), 12.0);
        assert_eq!(weighted_median(&[(5.0, 1.0), (9.0, 3.0)]), 9.0);
    }

    #[test]
    fn the_mean_shift_averages_the_cluster_and_ignores_the_outliers() {
        let mut fusion = WeightedMedianFusion::new(FusionConfig::default());
        for (depth, height) in [(29.0, 16.0), (30.0, 17.0), (31.0, 18.0), (45.0, 34.0)] {
            fusion.add(dims(depth, height), 2.0);
        }
        // Medians 30.5 / 17.5; the values within ±2 cm of them average
        // 30 / 17, and the wrong pair (45, 34: two risers at once) is outside.
        assert_eq!(fusion.estimate(), Some(dims(30.0, 17.0)));
        let mut plain = WeightedMedianFusion::new(FusionConfig {
            mode_bandwidth_cm: 0.0,
            ..FusionConfig::default()
        });
        for (depth, height) in [(29.0, 16.0), (30.0, 17.0), (31.0, 18.0), (45.0, 34.0)] {
            plain.add(dims(depth, height), 2.0);
        }
        assert_eq!(plain.estimate(), Some(dims(30.5, 17.5)));
    }
}
