//! The radar's advance over the ground, dead-reckoned from the IMU, so that
//! the tracker can carry which riser is the first one across a swing.
//!
//! In stance the foot is on the ground and the tibia turns about the ankle:
//! a radar h_i above it, on a tibia inclined by ψ = γ − τ, sits h_i·sin ψ
//! behind the ankle, so its advance is the ankle's position minus
//! h_i·sin ψ, with no integration and no drift. In swing the ankle moves:
//! the horizontal acceleration (the specific force along the world's
//! forward axis, f_x·cos γ − f_z·sin γ; gravity has no horizontal part) is
//! integrated twice, from the stance's last velocity −h_i·cos ψ·dψ/dt.
//! At the next stance the ankle is put where the swing left the radar.
//! Over the 0.3–0.5 s of a swing an inclination error of 1° (a sixth of a
//! m/s² of gravity taken for acceleration) moves the radar by about 1 cm:
//! a stride's advance is known far better than a tread's depth, which a
//! swing otherwise makes ambiguous.
//!
//! The foot counts as planted once, for 0.1 s, the gait-phase detector has
//! said stance and a tibia turning about the ankle has explained the
//! accelerometer (in terminal swing the tibia turns slowly but the foot
//! still travels). The advance starts when the foot is first planted after
//! the filter (re)started (γ from an accelerometer in swing is no basis),
//! and starts again, with a new [`Odometry::epoch`], whenever the filter
//! restarts: two advances compare only within one epoch.
//!
//! ```
//! use dimrad_dimensioning::inclination::{AnklePivot, GaitPhase, InclinationEstimate};
//! use dimrad_dimensioning::odometry::Odometer;
//!
//! let pivot = AnklePivot { sensor_height_m: 0.45, tilt_rad: (-20f32).to_radians() };
//! let mut odometer = Odometer::new(pivot);
//! let stance = |t_s: f64, psi_rad: f32| InclinationEstimate {
//!     t_s,
//!     gamma_rad: psi_rad + pivot.tilt_rad,
//!     rate_radps: 0.0,
//!     phase: GaitPhase::Stance,
//!     odometry: None,
//! };
//! assert_eq!(odometer.update([0.0, 0.0, 9.81], &stance(0.0, 0.0), true), None, "not yet planted");
//! let start = odometer.update([0.0, 0.0, 9.81], &stance(0.1, 0.0), true).unwrap();
//! // The tibia leans forward by 10° about the planted ankle.
//! let later = odometer.update([0.0, 0.0, 9.81], &stance(0.2, (-10f32).to_radians()), true).unwrap();
//! let expected_m = 0.45 * (10f64).to_radians().sin();
//! assert!((later.advance_m - start.advance_m - expected_m).abs() < 1e-6);
//! ```

use serde::{Deserialize, Serialize};

use crate::inclination::{AnklePivot, GaitPhase, InclinationEstimate};

/// The radar's advance at one IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Horizontal advance over the ground since the epoch began, m
    /// (forward positive).
    pub advance_m: f64,
    /// Its rate, m/s.
    pub velocity_mps: f32,
    /// Which continuous run of the filter the advance belongs to.
    pub epoch: u32,
}

impl Odometry {
    /// How far the radar advanced from `earlier` to this one, m; `None`
    /// when they belong to different epochs.
    pub fn advance_since(&self, earlier: &Odometry) -> Option<f32> {
        (self.epoch == earlier.epoch).then_some((self.advance_m - earlier.advance_m) as f32)
    }
}

/// Stance must have lasted this long before the foot counts as planted,
/// s: at the turn of a swing the tibia's rate passes through zero, and the
/// gait-phase detector calls those few samples stance.
const PLANTED_AFTER_S: f64 = 0.1;

/// Where the dead reckoning stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Reckoning {
    t_s: f64,
    advance_m: f64,
    velocity_mps: f32,
    /// The ankle's position while the foot is planted, m on the advance's
    /// axis.
    ankle_m: f64,
    planted: bool,
}

/// The dead reckoning of the radar's advance (see the module
/// documentation). Its state serialises with the inclination filter's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometer {
    pivot: AnklePivot,
    reckoning: Option<Reckoning>,
    /// When the current stance began (`None` in swing).
    stance_since_s: Option<f64>,
    epoch: u32,
}

impl Odometer {
    /// An odometer for a radar mounted as `pivot` says.
    pub fn new(pivot: AnklePivot) -> Self {
        Self {
            pivot,
            reckoning: None,
            stance_since_s: None,
            epoch: 0,
        }
    }

    /// Forgets the advance: the filter restarted, so the next stance
    /// starts a new epoch.
    pub fn restart(&mut self) {
        self.stance_since_s = None;
        if self.reckoning.take().is_some() {
            self.epoch = self.epoch.wrapping_add(1);
        }
    }

    /// Takes the specific force `accel_mps2` (sensor axes) of the sample
    /// whose filtered inclination is `estimate`, and whether a tibia turning
    /// about the ankle explains that force (`on_pivot`); returns the
    /// advance at it, `None` until the foot was first planted.
    pub fn update(
        &mut self,
        accel_mps2: [f32; 3],
        estimate: &InclinationEstimate,
        on_pivot: bool,
    ) -> Option<Odometry> {
        let planted = if estimate.phase == GaitPhase::Stance && on_pivot {
            let since_s = *self.stance_since_s.get_or_insert(estimate.t_s);
            estimate.t_s - since_s >= PLANTED_AFTER_S
        } else {
            self.stance_since_s = None;
            false
        };
        let h_m = self.pivot.sensor_height_m;
        let psi_rad = estimate.gamma_rad - self.pivot.tilt_rad;
        let behind_ankle_m = f64::from(h_m * psi_rad.sin());
        let on_the_pivot = |ankle_m: f64| Reckoning {
            t_s: estimate.t_s,
            advance_m: ankle_m - behind_ankle_m,
            velocity_mps: -h_m * psi_rad.cos() * estimate.rate_radps,
            ankle_m,
            planted: true,
        };
        let reckoning = match (self.reckoning, planted) {
            (None, false) => return None,
            (None, true) => on_the_pivot(behind_ankle_m),
            // Heel strike: the ankle lands where the swing left it.
            (Some(last), true) if !last.planted => on_the_pivot(last.advance_m + behind_ankle_m),
            (Some(last), true) => on_the_pivot(last.ankle_m),
            (Some(last), false) => {
                let dt_s = (estimate.t_s - last.t_s).max(0.0);
                let (sin_gamma, cos_gamma) = estimate.gamma_rad.sin_cos();
                let forward_mps2 = accel_mps2[0] * cos_gamma - accel_mps2[2] * sin_gamma;
                let velocity_mps = last.velocity_mps + forward_mps2 * dt_s as f32;
                // Trapezoidal in velocity: the mean of the two ends.
                let mean_velocity_mps = 0.5 * f64::from(last.velocity_mps + velocity_mps);
                Reckoning {
                    t_s: estimate.t_s,
                    advance_m: last.advance_m + mean_velocity_mps * dt_s,
                    velocity_mps,
                    ankle_m: last.ankle_m,
                    planted: false,
                }
            }
        };
        self.reckoning = Some(reckoning);
        Some(Odometry {
            advance_m: reckoning.advance_m,
            velocity_mps: reckoning.velocity_mps,
            epoch: self.epoch,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PIVOT: AnklePivot = AnklePivot {
        sensor_height_m: 0.45,
        tilt_rad: -0.35,
    };
    const DT_S: f64 = 0.005;

    /// A sample of a level boresight (γ = 0) turning at `rate_radps`.
    fn sample(t_s: f64, rate_radps: f32, phase: GaitPhase) -> InclinationEstimate {
        InclinationEstimate {
            t_s,
            gamma_rad: 0.0,
            rate_radps,
            phase,
            odometry: None,
        }
    }

    /// Plants the foot: 0.105 s of stance turning at `rate_radps`, ending at
    /// `t_s`; returns the last advance.
    fn plant(odometer: &mut Odometer, t_s: f64, rate_radps: f32) -> Odometry {
        let mut last = None;
        for step in (0..=21).rev() {
            let at = sample(t_s - step as f64 * DT_S, rate_radps, GaitPhase::Stance);
            last = odometer.update([0.0, 0.0, 9.81], &at, true).or(last);
        }
        last.expect("planted after 0.1 s")
    }

    #[test]
    fn a_swing_is_dead_reckoned_and_the_next_stance_starts_where_it_left_the_radar() {
        let mut odometer = Odometer::new(PIVOT);
        let start = plant(&mut odometer, 0.1, 0.0);
        // A swing from rest to rest: 0.2 s at 2 m/s² forward (γ = 0: along
        // the boresight), then 0.2 s at 2 m/s² back.
        let mut swing_end = start;
        for step in 1..=80 {
            let at = sample(0.1 + step as f64 * DT_S, 0.0, GaitPhase::Swing);
            let forward_mps2 = if step <= 40 { 2.0 } else { -2.0 };
            swing_end = odometer
                .update([forward_mps2, 0.0, 9.81], &at, true)
                .unwrap();
        }
        let expected_m = 2.0 * 0.5 * 2.0 * 0.2f64.powi(2);
        let travelled_m = f64::from(swing_end.advance_since(&start).unwrap());
        assert!((travelled_m - expected_m).abs() < 1e-4, "{travelled_m}");
        // Heel strike: on the planted foot the radar stays where it landed.
        let landed = plant(&mut odometer, 0.6, 0.0);
        assert!((landed.advance_m - swing_end.advance_m).abs() < 1e-5);
        assert_eq!(landed.velocity_mps, 0.0);
    }

    #[test]
    fn a_moment_of_stance_at_the_turn_of_a_swing_does_not_plant_the_foot() {
        let mut odometer = Odometer::new(PIVOT);
        // The tibia turns forward at 2 rad/s at toe-off: the radar leaves
        // at h_i·cos ψ·2 rad/s.
        let start = plant(&mut odometer, 0.1, -2.0);
        let velocity_mps = start.velocity_mps;
        assert!((velocity_mps - 0.45 * 0.35f32.cos() * 2.0).abs() < 1e-5);
        let mut last = start;
        for step in 1..=80 {
            // 50 ms that the detector calls stance, mid-swing.
            let phase = if (30..40).contains(&step) {
                GaitPhase::Stance
            } else {
                GaitPhase::Swing
            };
            last = odometer
                .update(
                    [0.0, 0.0, 9.81],
                    &sample(0.1 + step as f64 * DT_S, 0.0, phase),
                    true,
                )
                .unwrap();
        }
        let travelled_m = last.advance_since(&start).unwrap();
        assert!(
            (travelled_m - velocity_mps * 0.4).abs() < 1e-4,
            "{travelled_m}"
        );
    }

    #[test]
    fn a_restart_starts_a_new_epoch_whose_advance_does_not_compare() {
        let mut odometer = Odometer::new(PIVOT);
        assert_eq!(
            odometer.update([0.0, 0.0, 9.81], &sample(0.0, 0.0, GaitPhase::Swing), true),
            None,
            "no advance before the foot is planted"
        );
        let before = plant(&mut odometer, 0.1, 0.0);
        odometer.restart();
        let after = plant(&mut odometer, 0.3, 0.0);
        assert_eq!(after.epoch, before.epoch + 1);
        assert_eq!(after.advance_since(&before), None);
    }
}
