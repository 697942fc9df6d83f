//! The walker: gait cycle, tibia inclination and the radar's pose over time.
//!
//! The instrumented leg alternates stance (ankle fixed on the ground, the
//! tibia rotating over it) and swing (the ankle travels one stride forward
//! and lifts by the foot clearance). The tibia inclination ψ(φ) over the
//! gait phase φ is a smooth periodic curve (a low-order Fourier series fitted
//! to heel-strike, toe-off and peak-flexion key angles); the plate sits at
//! the mount height h_i along the tibia, so the radar is at
//! ankle + h_i · (−sin ψ, cos ψ) with boresight inclination γ = τ + ψ
//! (conventions §1). Velocities and accelerations follow from this pose,
//! so the radar's own motion enters the signal and the IMU.
//!
//! ```
//! use dimrad_sim::gait::{Gait, Trajectory};
//! use dimrad_sim::params::WalkerParams;
//!
//! let walker = WalkerParams::default();
//! let gait = Gait::new(&walker)?;
//! let start = gait.pose(0.0);
//! assert!((start.position_m[0] + walker.start_distance_m).abs() < 1e-9);
//! // One full gait cycle later the radar is one stride further on.
//! let later = gait.pose(gait.cycle_period_s());
//! assert!((later.position_m[0] - start.position_m[0] - gait.stride_length_m()).abs() < 1e-9);
//! # Ok::<(), dimrad_sim::gait::GaitError>(())
//! ```

use std::f64::consts::TAU;

use crate::params::WalkerParams;

/// Where the radar is and where it looks, at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarPose {
    /// World position (x forward, y up), m.
    pub position_m: [f64; 2],
    /// Boresight inclination γ above the horizontal, rad (positive nose-up).
    pub gamma_rad: f64,
}

/// Anything that gives the radar's pose at any time: the gait, or a fixed
/// pose in tests.
pub trait Trajectory {
    /// The pose at `t_s` (seconds on the radar frame clock).
    fn pose(&self, t_s: f64) -> RadarPose;
}

/// A radar that does not move.
impl Trajectory for RadarPose {
    fn pose(&self, _t_s: f64) -> RadarPose {
        *self
    }
}

/// Why [`Gait::new`] rejected the walker.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// Speed, cadence or mount height is not finite and positive.
    #[error("walking speed, cadence and mount height must be positive")]
    NotPositive,
    /// The stance fraction is outside (0, 1).
    #[error("stance fraction {0} is outside (0, 1)")]
    StanceFraction(f64),
    /// The approach ends before it starts.
    #[error("the approach starts {start_m} m from the stairs and should end at {end_m} m")]
    Approach {
        /// Start distance, m.
        start_m: f64,
        /// End distance, m.
        end_m: f64,
    },
}

/// Harmonics kept in the tibia inclination curve: enough for the stance
/// ramp and the quick swing, smooth in every derivative.
const TIBIA_HARMONICS: usize = 4;
/// Samples of the key-angle spline used for the Fourier fit.
const TIBIA_FIT_SAMPLES: usize = 256;

/// The walker's gait and the radar's pose over time.
#[derive(Debug, Clone)]
pub struct Gait {
    mount_height_m: f64,
    mount_tilt_rad: f64,
    cycle_period_s: f64,
    stride_length_m: f64,
    stance_fraction: f64,
    foot_clearance_m: f64,
    initial_phase: f64,
    start_ankle_x_m: f64,
    approach_duration_s: f64,
    /// ψ(φ) = c₀ + Σ aₙ cos 2πnφ + bₙ sin 2πnφ, rad.
    tibia_cos: [f64; TIBIA_HARMONICS + 1],
    tibia_sin: [f64; TIBIA_HARMONICS + 1],
}

impl Gait {
    /// The gait of `walker`, placed so that the radar is
    /// `walker.start_distance_m` before the first riser at t = 0.
    pub fn new(walker: &WalkerParams) -> Result<Gait, GaitError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(walker.speed_mps)
            && positive(walker.cadence_steps_per_min)
            && positive(walker.mount_height_m))
        {
            return Err(GaitError::NotPositive);
        }
        if !(walker.stance_fraction > 0.0 && walker.stance_fraction < 1.0) {
            return Err(GaitError::StanceFraction(walker.stance_fraction));
        }
        if walker.start_distance_m.is_nan() || walker.start_distance_m <= walker.end_distance_m {
            return Err(GaitError::Approach {
                start_m: walker.start_distance_m,
                end_m: walker.end_distance_m,
            });
        }
        // A gait cycle is two steps (one per leg).
        let cycle_period_s = 2.0 * 60.0 / walker.cadence_steps_per_min;
        let (tibia_cos, tibia_sin) = fit_tibia_curve(walker);
        let mut gait = Gait {
            mount_height_m: walker.mount_height_m,
            mount_tilt_rad: walker.mount_tilt_deg.to_radians(),
            cycle_period_s,
            stride_length_m: walker.speed_mps * cycle_period_s,
            stance_fraction: walker.stance_fraction,
            foot_clearance_m: walker.foot_clearance_m,
            initial_phase: walker.initial_phase.rem_euclid(1.0),
            start_ankle_x_m: 0.0,
            approach_duration_s: (walker.start_distance_m - walker.end_distance_m)
                / walker.speed_mps,
            tibia_cos,
            tibia_sin,
        };
        gait.start_ankle_x_m = -walker.start_distance_m - gait.pose(0.0).position_m[0];
        Ok(gait)
    }

    /// Duration of one gait cycle (stride), s.
    pub fn cycle_period_s(&self) -> f64 {
        self.cycle_period_s
    }

    /// Distance the radar advances per gait cycle, m.
    pub fn stride_length_m(&self) -> f64 {
        self.stride_length_m
    }

    /// Time the walker needs from the start to the end distance, s.
    pub fn approach_duration_s(&self) -> f64 {
        self.approach_duration_s
    }

    /// Gait phase at `t_s`, in [0, 1): 0 is heel strike, stance until the
    /// stance fraction, then swing.
    pub fn phase(&self, t_s: f64) -> f64 {
        (self.initial_phase + t_s / self.cycle_period_s).rem_euclid(1.0)
    }

    /// Whether the instrumented foot is on the ground at `t_s`.
    pub fn is_stance(&self, t_s: f64) -> bool {
        self.phase(t_s) < self.stance_fraction
    }

    /// Tibia inclination ψ from vertical at `t_s`, rad (positive: foot
    /// ahead of the knee).
    pub fn tibia_inclination_rad(&self, t_s: f64) -> f64 {
        let angle = TAU * self.phase(t_s);
        (0..=TIBIA_HARMONICS).fold(0.0, |sum, n| {
            let nf = n as f64;
            sum + self.tibia_cos[n] * (nf * angle).cos() + self.tibia_sin[n] * (nf * angle).sin()
        })
    }

    /// The ankle (tibia pivot) at `t_s`: (x, lift above the floor), m.
    fn ankle_m(&self, t_s: f64) -> [f64; 2] {
        let cycles = self.initial_phase + t_s / self.cycle_period_s;
        let cycle = cycles.floor();
        let phase = cycles - cycle;
        let base_x_m = self.start_ankle_x_m + cycle * self.stride_length_m;
        if phase < self.stance_fraction {
            return [base_x_m, 0.0];
        }
        let u = (phase - self.stance_fraction) / (1.0 - self.stance_fraction);
        // Smootherstep travel and a u³(1−u)³ lift: continuous velocity and
        // acceleration at toe-off and heel strike.
        let travel = u * u * u * (u * (6.0 * u - 15.0) + 10.0);
        let lift = 64.0 * (u * (1.0 - u)).powi(3);
        [
            base_x_m + travel * self.stride_length_m,
            lift * self.foot_clearance_m,
        ]
    }
}

impl Trajectory for Gait {
    fn pose(&self, t_s: f64) -> RadarPose {
        let psi_rad = self.tibia_inclination_rad(t_s);
        let [ankle_x_m, lift_m] = self.ankle_m(t_s);
        RadarPose {
            position_m: [
                ankle_x_m - self.mount_height_m * psi_rad.sin(),
                lift_m + self.mount_height_m * psi_rad.cos(),
            ],
            gamma_rad: self.mount_tilt_rad + psi_rad,
        }
    }
}

/// The Fourier coefficients of ψ(φ): a periodic Catmull-Rom spline through
/// the key angles (heel strike, mid-stance, toe-off, peak swing flexion,
/// late-swing extension), sampled and reduced to [`TIBIA_HARMONICS`].
fn fit_tibia_curve(
    walker: &WalkerParams,
) -> ([f64; TIBIA_HARMONICS + 1], [f64; TIBIA_HARMONICS + 1]) {
    let s = walker.stance_fraction;
    let swing = 1.0 - s;
    let [heel, toe, peak] = [
        walker.heel_strike_deg,
        walker.toe_off_deg,
        walker.swing_peak_deg,
    ]
    .map(|deg| (deg * walker.amplitude_scale).to_radians());
    let keys = [
        (0.0, heel),
        (0.5 * s, 0.5 * (heel + toe)),
        (s, toe),
        (s + 0.3 * swing, peak),
        (s + 0.85 * swing, 1.1 * heel),
    ];
    let spline = |phase: f64| -> f64 {
        let n = keys.len();
        let i = keys.iter().rposition(|&(p, _)| p <= phase).unwrap_or(0);
        let key = |j: isize| -> (f64, f64) {
            let wrapped = j.rem_euclid(n as isize) as usize;
            let turns = j.div_euclid(n as isize) as f64;
            (keys[wrapped].0 + turns, keys[wrapped].1)
        };
        let i = i as isize;
        let (p0, y0) = key(i - 1);
        let (p1, y1) = key(i);
        let (p2, y2) = key(i + 1);
        let (p3, y3) = key(i + 2);
        let u = (phase - p1) / (p2 - p1);
        // Non-uniform Catmull-Rom tangents (finite differences over the key spacing).
        let m1 = (y2 - y0) / (p2 - p0) * (p2 - p1);
        let m2 = (y3 - y1) / (p3 - p1) * (p2 - p1);
        let (u2, u3) = (u * u, u * u * u);
        (2.0 * u3 - 3.0 * u2 + 1.0) * y1
            + (u3 - 2.0 * u2 + u) * m1
            + (-2.0 * u3 + 3.0 * u2) * y2
            + (u3 - u2) * m2
    };
    let mut cos = [0.0; TIBIA_HARMONICS + 1];
    let mut sin = [0.0; TIBIA_HARMONICS + 1];
    for k in 0..TIBIA_FIT_SAMPLES {
        let phase = k as f64 / TIBIA_FIT_SAMPLES as f64;
        let value = spline(phase);
        for n in 0..=TIBIA_HARMONICS {
            let angle = TAU * n as f64 * phase;
            let weight = if n == 0 { 1.0 } else { 2.0 } / TIBIA_FIT_SAMPLES as f64;
            cos[n] += weight * value * angle.cos();
            sin[n] += weight * value * angle.sin();
        }
    }
    (cos, sin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tibia_curve_passes_near_its_key_angles() {
        let walker = WalkerParams::default();
        let gait = Gait::new(&walker).unwrap();
        let period = gait.cycle_period_s();
        let psi_deg = |phase: f64| gait.tibia_inclination_rad(phase * period).to_degrees();
        assert!((psi_deg(0.0) - 20.0).abs() < 5.0, "{}", psi_deg(0.0));
        assert!((psi_deg(0.6) + 35.0).abs() < 6.0, "{}", psi_deg(0.6));
        let min = (0..100)
            .map(|k| psi_deg(k as f64 / 100.0))
            .fold(f64::MAX, f64::min);
        assert!((min + 55.0).abs() < 6.0, "{min}");
    }

    #[test]
    fn the_radar_height_is_the_mount_height_times_cos_psi_in_stance() {
        let gait = Gait::new(&WalkerParams::default()).unwrap();
        for k in 0..20 {
            let t_s = k as f64 * 0.05;
            let pose = gait.pose(t_s);
            let psi = gait.tibia_inclination_rad(t_s);
            assert!((pose.gamma_rad - (psi - 20f64.to_radians())).abs() < 1e-12);
            if gait.is_stance(t_s) {
                assert!((pose.position_m[1] - 0.45 * psi.cos()).abs() < 1e-12);
            } else {
                assert!(pose.position_m[1] >= 0.45 * psi.cos() - 1e-12);
            }
        }
    }

    #[test]
    fn invalid_walkers_are_rejected() {
        let walker = |f: fn(&mut WalkerParams)| {
            let mut w = WalkerParams::default();
            f(&mut w);
            Gait::new(&w).err()
        };
        assert_eq!(walker(|w| w.speed_mps = 0.0), Some(GaitError::NotPositive));
        assert_eq!(
            walker(|w| w.stance_fraction = 1.0),
            Some(GaitError::StanceFraction(1.0))
        );
        assert!(matches!(
            walker(|w| w.end_distance_m = 5.0),
            Some(GaitError::Approach { .. })
        ));
    }
}
