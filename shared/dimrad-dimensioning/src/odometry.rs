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
//! The next stance's ankle lands where the swing left the radar when the
//! foot reached the ground.
//! Over the 0.3–0.5 s of a swing an inclination error of 1° (a sixth of a
//! m/s² of gravity taken for acceleration) moves the radar by about 1 cm:
//! a stride's advance is known far better than a tread's depth, which a
//! swing otherwise makes ambiguous.
//!
//! The foot counts as planted once, for 0.1 s, the gait-phase detector has
//! said stance and a tibia turning about the ankle has explained the
//! accelerometer (in terminal swing the tibia turns slowly but the foot
//! still travels); until then the advance is dead-reckoned, and from then
//! on it follows the pivot about the ankle where the foot landed. The
//! advance starts when the foot is first planted after
//! the filter (re)started (γ from an accelerometer in swing is no basis),
//! and starts again, with a new [`Odometry::epoch`], whenever the filter
//! restarts: two advances compare only within one epoch.
//!
//! ```
//! use dimrad_dimensioning::odometry::{Odometer, TibiaSample};
//!
//! let tilt_rad = (-20f32).to_radians();
//! let mut odometer = Odometer::new(0.45, tilt_rad);
//! let planted = |t_s: f64, psi_rad: f32| TibiaSample {
//!     t_s,
//!     gamma_rad: psi_rad + tilt_rad,
//!     rate_radps: 0.0,
//!     accel_mps2: [0.0, 0.0, 9.81],
//!     foot_on_ground: true,
//! };
//! assert_eq!(odometer.update(&planted(0.0, 0.0)), None, "not yet planted");
//! let start = odometer.update(&planted(0.1, 0.0)).unwrap();
//! // The tibia leans forward by 10° about the planted ankle.
//! let later = odometer.update(&planted(0.2, (-10f32).to_radians())).unwrap();
//! let expected_m = 0.45 * (10f64).to_radians().sin();
//! assert!((later.advance_m - start.advance_m - expected_m).abs() < 1e-6);
//! ```

use serde::{Deserialize, Serialize};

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

/// One IMU sample with the inclination filter's view of it: what the
/// odometer needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TibiaSample {
    /// Time, s.
    pub t_s: f64,
    /// The filtered inclination γ, rad.
    pub gamma_rad: f32,
    /// dγ/dt, rad/s.
    pub rate_radps: f32,
    /// Specific force in the sensor's axes (x boresight, z up), m/s².
    pub accel_mps2: [f32; 3],
    /// Whether the gait-phase detector says stance and a tibia turning
    /// about the ankle explains the accelerometer.
    pub foot_on_ground: bool,
}

/// The foot must have been on the ground this long before it counts as
/// planted, s: at the turn of a swing the tibia's rate passes through zero,
/// and the gait-phase detector calls those few samples stance.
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

/// Where a stance began.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct StanceStart {
    since_s: f64,
    /// The ankle's position, m on the advance's axis.
    ankle_m: f64,
}

/// The dead reckoning of the radar's advance (see the module
/// documentation). Its state serialises with the inclination filter's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometer {
    /// h_i: sensor height above the ankle with the tibia vertical, m.
    sensor_height_m: f32,
    /// τ: boresight inclination with the tibia vertical, rad.
    tilt_rad: f32,
    reckoning: Option<Reckoning>,
    /// When the current stance began and where its ankle landed (`None`
    /// in swing).
    stance: Option<StanceStart>,
    epoch: u32,
}

impl Odometer {
    /// An odometer for a sensor `sensor_height_m` above the ankle, its
    /// boresight inclined by `tilt_rad` with the tibia vertical.
    pub fn new(sensor_height_m: f32, tilt_rad: f32) -> Self {
        Self {
            sensor_height_m,
            tilt_rad,
            reckoning: None,
            stance: None,
            epoch: 0,
        }
    }

    /// Forgets the advance: the filter restarted, so the next stance
    /// starts a new epoch.
    pub fn restart(&mut self) {
        self.stance = None;
        if self.reckoning.take().is_some() {
            self.epoch = self.epoch.wrapping_add(1);
        }
    }

    /// Takes one sample; returns the advance at it, `None` until the foot
    /// was first planted.
    pub fn update(&mut self, sample: &TibiaSample) -> Option<Odometry> {
        let on_the_ground = sample.foot_on_ground;
        // The stance the foot is planted in, once it has lasted.
        let planted_in = self
            .stance
            .filter(|stance| on_the_ground && sample.t_s - stance.since_s >= PLANTED_AFTER_S);
        let h_m = self.sensor_height_m;
        let psi_rad = sample.gamma_rad - self.tilt_rad;
        let behind_ankle_m = f64::from(h_m * psi_rad.sin());
        let on_the_pivot = |ankle_m: f64| Reckoning {
            t_s: sample.t_s,
            advance_m: ankle_m - behind_ankle_m,
            velocity_mps: -h_m * psi_rad.cos() * sample.rate_radps,
            ankle_m,
            planted: true,
        };
        let reckoning = match (self.reckoning, planted_in) {
            (Some(last), Some(_)) if last.planted => Some(on_the_pivot(last.ankle_m)),
            // Newly planted: the ankle is where the stance began.
            (_, Some(stance)) => Some(on_the_pivot(stance.ankle_m)),
            (None, None) => None,
            (Some(last), None) => {
                let dt_s = (sample.t_s - last.t_s).max(0.0);
                let (sin_gamma, cos_gamma) = sample.gamma_rad.sin_cos();
                let [along_x, _, along_z] = sample.accel_mps2;
                let forward_mps2 = along_x * cos_gamma - along_z * sin_gamma;
                let velocity_mps = last.velocity_mps + forward_mps2 * dt_s as f32;
                // Trapezoidal in velocity: the mean of the two ends.
                let mean_velocity_mps = 0.5 * f64::from(last.velocity_mps + velocity_mps);
                Some(Reckoning {
                    t_s: sample.t_s,
                    advance_m: last.advance_m + mean_velocity_mps * dt_s,
                    velocity_mps,
                    ankle_m: last.ankle_m,
                    planted: false,
                })
            }
        };
        if !on_the_ground {
            self.stance = None;
        } else if self.stance.is_none() {
            // Heel strike: the ankle lands where the radar is now, h_i·sin ψ
            // ahead of it.
            self.stance = Some(StanceStart {
                since_s: sample.t_s,
                ankle_m: reckoning.map_or(0.0, |r| r.advance_m) + behind_ankle_m,
            });
        }
        let reckoning = reckoning?;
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

    const DT_S: f64 = 0.005;

    fn odometer() -> Odometer {
        Odometer::new(0.45, -0.35)
    }

    /// A sample of a level boresight (γ = 0) turning at `rate_radps`, with
    /// `forward_mps2` along it.
    fn sample(t_s: f64, rate_radps: f32, forward_mps2: f32, foot_on_ground: bool) -> TibiaSample {
        TibiaSample {
            t_s,
            gamma_rad: 0.0,
            rate_radps,
            accel_mps2: [forward_mps2, 0.0, 9.81],
            foot_on_ground,
        }
    }

    /// Plants the foot: 0.105 s on the ground turning at `rate_radps`,
    /// ending at `t_s`; returns the last advance.
    fn plant(odometer: &mut Odometer, t_s: f64, rate_radps: f32) -> Odometry {
        let mut last = None;
        for step in (0..=21).rev() {
            let at = sample(t_s - step as f64 * DT_S, rate_radps, 0.0, true);
            last = odometer.update(&at).or(last);
        }
        last.expect("planted after 0.1 s")
    }

    #[test]
    fn a_swing_is_dead_reckoned_and_the_next_stance_starts_where_it_left_the_radar() {
        let mut odometer = odometer();
        let start = plant(&mut odometer, 0.1, 0.0);
        // A swing from rest to rest: 0.2 s at 2 m/s² forward (γ = 0: along
        // the boresight), then 0.2 s at 2 m/s² back.
        let mut swing_end = start;
        for step in 1..=80 {
            let forward_mps2 = if step <= 40 { 2.0 } else { -2.0 };
            let at = sample(0.1 + step as f64 * DT_S, 0.0, forward_mps2, false);
            swing_end = odometer.update(&at).unwrap();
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
        let mut odometer = odometer();
        // The tibia turns forward at 2 rad/s at toe-off: the radar leaves
        // at h_i·cos ψ·2 rad/s.
        let start = plant(&mut odometer, 0.1, -2.0);
        let velocity_mps = start.velocity_mps;
        assert!((velocity_mps - 0.45 * 0.35f32.cos() * 2.0).abs() < 1e-5);
        let mut last = start;
        for step in 1..=80 {
            // 50 ms that look like stance, mid-swing.
            let on_ground = (30..40).contains(&step);
            last = odometer
                .update(&sample(0.1 + step as f64 * DT_S, 0.0, 0.0, on_ground))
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
        let mut odometer = odometer();
        assert_eq!(
            odometer.update(&sample(0.0, 0.0, 0.0, false)),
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
