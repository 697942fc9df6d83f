//! Stair corners from a radar frame's targets: the IMU correction and the
//! search for a pair of consecutive corners (paper Sec. II-C).
//!
//! ```
//! use dimrad_core::geometry::RadarTarget;
//! use dimrad_dimensioning::corners::{correct, find_corner_pair, StairStandards};
//!
//! let gamma_rad = (-20f32).to_radians();
//! // Two nosings 30 cm apart and 17 cm up, seen by a radar 45 cm above the
//! // floor, 1.5 m before the first one.
//! let target = |x: f32, y: f32, power_db| RadarTarget {
//!     range_m: x.hypot(y),
//!     angle_rad: y.atan2(x) - gamma_rad,
//!     power_db,
//!     snr_db: 20.0,
//! };
//! let corners = [
//!     correct(&target(1.5, -0.28, 30.0), gamma_rad),
//!     correct(&target(1.8, -0.11, 28.0), gamma_rad),
//! ];
//! let pair = find_corner_pair(&corners, &StairStandards::default()).unwrap();
//! assert!((pair.dimensions.depth_cm - 30.0).abs() < 0.01);
//! assert!((pair.dimensions.height_cm - 17.0).abs() < 0.01);
//! ```

use dimrad_core::geometry::RadarTarget;
use serde::{Deserialize, Serialize};

use crate::StairDimensions;

/// A target placed in the world's sagittal plane relative to the radar.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Corner {
    /// Distance from the radar, m.
    pub range_m: f32,
    /// True elevation θᵗ = γ + θ, rad (positive above the horizontal).
    pub elevation_rad: f32,
    /// Horizontal distance ahead of the radar, r·cos θᵗ, m.
    pub x_m: f32,
    /// Height relative to the radar, r·sin θᵗ, m (negative below it).
    pub y_m: f32,
    /// Received power, dB.
    pub power_db: f32,
}

/// Places a target with the radar's inclination γ (conventions §1).
pub fn correct(target: &RadarTarget, gamma_rad: f32) -> Corner {
    let elevation_rad = gamma_rad + target.angle_rad;
    let (sin, cos) = elevation_rad.sin_cos();
    Corner {
        range_m: target.range_m,
        elevation_rad,
        x_m: target.range_m * cos,
        y_m: target.range_m * sin,
        power_db: target.power_db,
    }
}

/// The building-code box a pair of consecutive corners must fall in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StairStandards {
    /// Smallest accepted depth, cm.
    pub depth_min_cm: f32,
    /// Largest accepted depth, cm.
    pub depth_max_cm: f32,
    /// Smallest accepted height, cm.
    pub height_min_cm: f32,
    /// Largest accepted height, cm.
    pub height_max_cm: f32,
}

impl Default for StairStandards {
    /// The paper's standards: depth 22–35 cm, height 10–22 cm.
    fn default() -> Self {
        Self {
            depth_min_cm: 22.0,
            depth_max_cm: 35.0,
            height_min_cm: 10.0,
            height_max_cm: 22.0,
        }
    }
}

impl StairStandards {
    /// Whether the dimensions fall inside the box (bounds included).
    pub fn accepts(&self, dimensions: &StairDimensions) -> bool {
        (self.depth_min_cm..=self.depth_max_cm).contains(&dimensions.depth_cm)
            && (self.height_min_cm..=self.height_max_cm).contains(&dimensions.height_cm)
    }
}

/// Two corners taken as consecutive stair corners, and what they imply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerPair {
    /// The nearer, lower corner c₁.
    pub lower: Corner,
    /// The next corner up, c₂.
    pub upper: Corner,
    /// d = x₂ − x₁ and h = y₂ − y₁, cm: the initial estimate.
    pub dimensions: StairDimensions,
}

/// Finds the pair of consecutive corners among `corners` (strongest first,
/// as the DSP chain orders its targets).
///
/// Rule, when several pairs fall inside the standards: the pair whose weaker
/// corner is strongest wins (pairs are tried in the order of the weaker
/// corner's rank, then of the stronger one's), which is "strongest
/// reflections first" from the paper. `None` when no pair qualifies.
pub fn find_corner_pair(corners: &[Corner], standards: &StairStandards) -> Option<CornerPair> {
    for (weaker_rank, weaker) in corners.iter().enumerate() {
        for stronger in &corners[..weaker_rank] {
            let (lower, upper) = if weaker.x_m < stronger.x_m {
                (weaker, stronger)
            } else {
                (stronger, weaker)
            };
            let dimensions = StairDimensions {
                depth_cm: (upper.x_m - lower.x_m) * 100.0,
                height_cm: (upper.y_m - lower.y_m) * 100.0,
            };
            if standards.accepts(&dimensions) {
                return Some(CornerPair {
                    lower: *lower,
                    upper: *upper,
                    dimensions,
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(x_m: f32, y_m: f32, power_db: f32) -> Corner {
        Corner {
            range_m: x_m.hypot(y_m),
            elevation_rad: y_m.atan2(x_m),
            x_m,
            y_m,
            power_db,
        }
    }

    #[test]
    fn correction_adds_gamma_to_the_angle_of_arrival() {
        let target = RadarTarget {
            range_m: 2.0,
            angle_rad: 0.1,
            ..RadarTarget::default()
        };
        let placed = correct(&target, -0.3);
        assert!((placed.elevation_rad - (-0.2)).abs() < 1e-6);
        assert!((placed.x_m - 2.0 * (-0.2f32).cos()).abs() < 1e-6);
        assert!((placed.y_m - 2.0 * (-0.2f32).sin()).abs() < 1e-6);
        assert!(placed.y_m < 0.0, "below the radar");
    }

    #[test]
    fn no_pair_without_two_corners_in_the_standards() {
        let standards = StairStandards::default();
        assert_eq!(find_corner_pair(&[], &standards), None);
        assert_eq!(
            find_corner_pair(&[corner(1.0, -0.3, 10.0)], &standards),
            None
        );
        // A riser's foot and its nosing: no depth.
        let riser = [corner(1.0, -0.3, 10.0), corner(1.0, -0.13, 9.0)];
        assert_eq!(find_corner_pair(&riser, &standards), None);
        // A wall: everything at one depth.
        let floor = [corner(1.0, -0.45, 10.0), corner(1.5, -0.45, 9.0)];
        assert_eq!(find_corner_pair(&floor, &standards), None);
    }

    #[test]
    fn the_order_of_the_two_corners_in_the_list_does_not_matter() {
        let standards = StairStandards::default();
        let a = corner(1.0, -0.3, 10.0);
        let b = corner(1.3, -0.13, 12.0);
        let forward = find_corner_pair(&[a, b], &standards).unwrap();
        let backward = find_corner_pair(&[b, a], &standards).unwrap();
        assert_eq!(forward, backward);
        assert_eq!(forward.lower, a);
        assert!((forward.dimensions.depth_cm - 30.0).abs() < 1e-3);
        assert!((forward.dimensions.height_cm - 17.0).abs() < 1e-3);
    }

    #[test]
    fn the_pair_with_the_strongest_weaker_corner_wins() {
        let standards = StairStandards::default();
        // Ranks 0 and 2 qualify, ranks 1 and 2 qualify, ranks 0 and 3 too:
        // the pair completed first (by rank 2) with the stronger partner (0).
        let corners = [
            corner(1.0, -0.30, 30.0),
            corner(1.05, -0.31, 29.0),
            corner(1.3, -0.13, 28.0),
            corner(1.28, -0.12, 27.0),
        ];
        let pair = find_corner_pair(&corners, &standards).unwrap();
        assert_eq!(pair.lower, corners[0]);
        assert_eq!(pair.upper, corners[2]);
    }

    #[test]
    fn standards_bounds_are_inclusive_and_configurable() {
        let standards = StairStandards {
            depth_min_cm: 20.0,
            depth_max_cm: 40.0,
            height_min_cm: 5.0,
            height_max_cm: 25.0,
        };
        let edge = StairDimensions {
            depth_cm: 40.0,
            height_cm: 5.0,
        };
        assert!(standards.accepts(&edge));
        assert!(!StairStandards::default().accepts(&edge));
    }
}
