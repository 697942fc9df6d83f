//! The radar's inclination γ, its rate and the gait phase from the IMU, and
//! γ at any radar frame's time.
//!
//! [`InclinationFilter`] is a complementary filter: the gyroscope's pitch
//! rate (dγ/dt = −gy, conventions §3.4) integrated, pulled toward the
//! accelerometer's gravity direction γ = atan2(ax, az) with time constant
//! [`ImuFilterConfig::time_constant_s`]. The shank's own acceleration is
//! removed first when the mount is known ([`InclinationFilter::with_ankle_pivot`]):
//! in stance the tibia turns about the ankle, so a sensor h_i above it
//! accelerates by h_i·ψ̈ tangentially and h_i·ψ̇² toward the ankle, both
//! known from the gyroscope. Whatever remains unexplained — the specific
//! force differs from g by more than
//! [`ImuFilterConfig::accel_trust_band_mps2`], as in swing — makes the filter
//! ignore the accelerometer, and the gyroscope alone carries γ. The gyro bias is estimated
//! whenever the sensor rests. With the mount known, every estimate also
//! carries the radar's dead-reckoned advance over the ground
//! ([`crate::odometry`]). [`InclinationHistory`] keeps the recent
//! estimates and interpolates γ at a frame's time; a missing or stale IMU is
//! an error, never a constant.
//!
//! ```
//! use dimrad_dimensioning::inclination::{ImuFilterConfig, ImuSample, InclinationFilter};
//!
//! let mut filter = InclinationFilter::new(ImuFilterConfig::default());
//! let gamma = (-20f32).to_radians();
//! let at_rest = ImuSample {
//!     t_s: 0.0,
//!     accel_mps2: [9.81 * gamma.sin(), 0.0, 9.81 * gamma.cos()],
//!     gyro_radps: [0.0; 3],
//! };
//! let estimate = filter.update(&at_rest);
//! assert!((estimate.gamma_rad - gamma).abs() < 1e-6);
//! ```

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

pub use dimrad_core::imu::ImuSample;

use crate::odometry::{Odometer, Odometry, TibiaSample};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_MPS2: f32 = 9.806_65;

/// Stance (foot on the ground, shank turning slowly) or swing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitPhase {
    /// The foot is on the ground.
    #[default]
    Stance,
    /// The leg swings forward.
    Swing,
}

/// Settings of the inclination filter and gait-phase detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuFilterConfig {
    /// Complementary-filter time constant, s: how slowly the accelerometer
    /// corrects the integrated gyroscope.
    pub time_constant_s: f32,
    /// The accelerometer is trusted only while |‖a‖ − g| is below this, m/s².
    pub accel_trust_band_mps2: f32,
    /// The sensor rests when |gy − bias| stays below this, rad/s …
    pub rest_rate_radps: f32,
    /// … and |‖a‖ − g| below this, m/s² …
    pub rest_accel_band_mps2: f32,
    /// … for at least this long, s; then the gyro bias is re-estimated.
    pub rest_min_duration_s: f32,
    /// Swing starts when |dγ/dt| exceeds this, rad/s.
    pub swing_enter_rate_radps: f32,
    /// Swing ends when |dγ/dt| falls below this, rad/s.
    pub swing_exit_rate_radps: f32,
    /// A gap between samples longer than this restarts the filter from the
    /// accelerometer, s.
    pub max_gap_s: f32,
}

impl Default for ImuFilterConfig {
    /// τ = 0.2 s; accelerometer trusted within ±1.5 m/s² of g; rest below
    /// 0.05 rad/s and ±0.3 m/s² for 0.5 s; swing above 2.0 rad/s (≈ 115 °/s),
    /// back to stance below 1.2 rad/s; gaps over 0.2 s restart the filter.
    fn default() -> Self {
        Self {
            time_constant_s: 0.2,
            accel_trust_band_mps2: 1.5,
            rest_rate_radps: 0.05,
            rest_accel_band_mps2: 0.3,
            rest_min_duration_s: 0.5,
            swing_enter_rate_radps: 2.0,
            swing_exit_rate_radps: 1.2,
            max_gap_s: 0.2,
        }
    }
}

/// The filter's state after one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct InclinationEstimate {
    /// Time of the sample, s.
    pub t_s: f64,
    /// γ, rad.
    pub gamma_rad: f32,
    /// dγ/dt (bias removed), rad/s: the tibia's angular rate in the sagittal plane.
    pub rate_radps: f32,
    /// Stance or swing.
    pub phase: GaitPhase,
    /// The radar's advance over the ground, dead-reckoned (`None` without
    /// a known mount, and before the first stance).
    pub odometry: Option<Odometry>,
}

/// Complementary filter for γ with gyro-bias estimation at rest and a
/// hysteresis gait-phase detector. Its whole state (estimate, gyro bias,
/// rest interval) serialises, so that a replay can start where a running
/// worker was.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InclinationFilter {
    config: ImuFilterConfig,
    pivot: Option<AnklePivot>,
    odometer: Option<Odometer>,
    last: Option<InclinationEstimate>,
    gyro_bias_radps: f32,
    rest: RestWindow,
    restarts: u64,
    /// Accelerometer samples that corrected γ since the filter (re)started:
    /// while few, their mean outweighs the time constant's gain.
    accel_corrections: u32,
}

/// Where the sensor sits relative to the ankle, about which the tibia turns
/// in stance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnklePivot {
    /// h_i: sensor height above the ankle with the tibia vertical, m.
    pub sensor_height_m: f32,
    /// τ: boresight inclination with the tibia vertical, rad.
    pub tilt_rad: f32,
}

impl AnklePivot {
    /// The specific force the sensor measures without its own acceleration:
    /// `accel` minus h_i·ψ̈ (tangential) and h_i·ψ̇² (toward the ankle), with
    /// ψ = γ − τ, in the sensor's x (boresight) and z axes.
    fn gravity_only(
        &self,
        accel_mps2: [f32; 3],
        gamma_rad: f32,
        rate_radps: f32,
        rate_change_radps2: f32,
    ) -> [f32; 3] {
        let psi = gamma_rad - self.tilt_rad;
        let (sin_psi, cos_psi) = psi.sin_cos();
        let h = self.sensor_height_m;
        // World (forward, up) acceleration of a point h above the ankle on a
        // tibia inclined by ψ (top forward for ψ < 0).
        let tangential = h * rate_change_radps2;
        let centripetal = h * rate_radps * rate_radps;
        let forward = -tangential * cos_psi + centripetal * sin_psi;
        let up = -tangential * sin_psi - centripetal * cos_psi;
        let (sin_g, cos_g) = gamma_rad.sin_cos();
        let along_x = forward * cos_g + up * sin_g;
        let along_z = -forward * sin_g + up * cos_g;
        [
            accel_mps2[0] - along_x,
            accel_mps2[1],
            accel_mps2[2] - along_z,
        ]
    }
}

/// Running mean of gy over the current rest interval.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct RestWindow {
    since_s: Option<f64>,
    gy_sum: f64,
    samples: u32,
}

impl InclinationFilter {
    /// A filter that starts from the first sample's accelerometer.
    pub fn new(config: ImuFilterConfig) -> Self {
        Self {
            config,
            pivot: None,
            odometer: None,
            last: None,
            gyro_bias_radps: 0.0,
            rest: RestWindow::default(),
            restarts: 0,
            accel_corrections: 0,
        }
    }

    /// Removes the shank's rotation-induced acceleration before the
    /// accelerometer corrects γ (see the module documentation), and
    /// dead-reckons the radar's advance ([`Odometer`]).
    pub fn with_ankle_pivot(mut self, pivot: AnklePivot) -> Self {
        self.pivot = Some(pivot);
        self.odometer = Some(Odometer::new(pivot.sensor_height_m, pivot.tilt_rad));
        self
    }

    /// The current gyro bias estimate of gy, rad/s (0 until the sensor has
    /// rested once).
    pub fn gyro_bias_radps(&self) -> f32 {
        self.gyro_bias_radps
    }

    /// How often a gap or a step back in time restarted the filter.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Takes over `saved`, the state of a filter with the same settings and
    /// mount (serialised by a running worker); false, and nothing changes,
    /// when they differ from this filter's.
    pub fn continue_from(&mut self, saved: Self) -> bool {
        if saved.config != self.config || saved.pivot != self.pivot {
            return false;
        }
        *self = saved;
        true
    }

    /// Takes one sample; returns the new estimate.
    pub fn update(&mut self, sample: &ImuSample) -> InclinationEstimate {
        let raw_error_mps2 = (norm(sample.accel_mps2) - STANDARD_GRAVITY_MPS2).abs();
        let gy = sample.gyro_radps[1];
        self.track_rest(sample.t_s, gy, raw_error_mps2);
        let rate_radps = -(gy - self.gyro_bias_radps);

        let trusted_raw = raw_error_mps2 < self.config.accel_trust_band_mps2;
        // Whether the ankle pivot explains the accelerometer (the foot is on
        // the ground).
        let mut on_pivot = false;
        let gamma_rad = match self.last {
            Some(last) if self.is_continuous(last.t_s, sample.t_s) => {
                let dt_s = (sample.t_s - last.t_s) as f32;
                let predicted = last.gamma_rad + rate_radps * dt_s;
                let accel = match self.pivot {
                    Some(pivot) => {
                        let rate_change = (rate_radps - last.rate_radps) / dt_s;
                        pivot.gravity_only(sample.accel_mps2, predicted, rate_radps, rate_change)
                    }
                    None => sample.accel_mps2,
                };
                let accel_error_mps2 = (norm(accel) - STANDARD_GRAVITY_MPS2).abs();
                let trusted = accel_error_mps2 < self.config.accel_trust_band_mps2;
                on_pivot = self.pivot.is_some() && trusted;
                if trusted {
                    self.accel_corrections = self.accel_corrections.saturating_add(1);
                    let gain = self.accel_gain(dt_s);
                    predicted + gain * (accel[0].atan2(accel[2]) - predicted)
                } else {
                    predicted
                }
            }
            Some(_) => {
                self.restarts += 1;
                if let Some(odometer) = self.odometer.as_mut() {
                    odometer.restart();
                }
                self.restart(sample, trusted_raw)
            }
            None => self.restart(sample, trusted_raw),
        };
        let previous_phase = self.last.map_or(GaitPhase::Stance, |last| last.phase);
        let phase = match previous_phase {
            GaitPhase::Stance if rate_radps.abs() > self.config.swing_enter_rate_radps => {
                GaitPhase::Swing
            }
            GaitPhase::Swing if rate_radps.abs() < self.config.swing_exit_rate_radps => {
                GaitPhase::Stance
            }
            unchanged => unchanged,
        };
        let mut estimate = InclinationEstimate {
            t_s: sample.t_s,
            gamma_rad,
            rate_radps,
            phase,
            odometry: None,
        };
        estimate.odometry = self.odometer.as_mut().and_then(|odometer| {
            odometer.update(&TibiaSample {
                t_s: sample.t_s,
                gamma_rad,
                rate_radps,
                accel_mps2: sample.accel_mps2,
                foot_on_ground: phase == GaitPhase::Stance && on_pivot,
            })
        });
        self.last = Some(estimate);
        estimate
    }

    /// γ from the accelerometer alone, at the start or after a gap. An
    /// accelerometer outside the trust band (a start in swing) gives only a
    /// provisional γ, which the first trusted sample replaces.
    fn restart(&mut self, sample: &ImuSample, trusted: bool) -> f32 {
        self.accel_corrections = u32::from(trusted);
        sample.accel_mps2[0].atan2(sample.accel_mps2[2])
    }

    /// The accelerometer's weight in the n-th correction since a restart:
    /// the complementary filter's dt/(τ + dt), but at least 1/n. γ then
    /// starts as the mean of the first trusted accelerometer samples (each
    /// carried on by the gyroscope) instead of converging from whatever the
    /// first sample said with the time constant, which took about 2 s from
    /// a start in swing (tens of degrees off).
    fn accel_gain(&self, dt_s: f32) -> f32 {
        let tau = self.config.time_constant_s;
        (dt_s / (tau + dt_s)).max(1.0 / self.accel_corrections.max(1) as f32)
    }

    fn is_continuous(&self, last_t_s: f64, t_s: f64) -> bool {
        t_s > last_t_s && t_s - last_t_s <= f64::from(self.config.max_gap_s)
    }

    fn track_rest(&mut self, t_s: f64, gy: f32, accel_error_mps2: f32) {
        let resting = (gy - self.gyro_bias_radps).abs() < self.config.rest_rate_radps
            && accel_error_mps2 < self.config.rest_accel_band_mps2;
        if !resting {
            self.rest = RestWindow::default();
            return;
        }
        let since_s = *self.rest.since_s.get_or_insert(t_s);
        self.rest.gy_sum += f64::from(gy);
        self.rest.samples += 1;
        if t_s - since_s >= f64::from(self.config.rest_min_duration_s) {
            self.gyro_bias_radps = (self.rest.gy_sum / f64::from(self.rest.samples)) as f32;
        }
    }
}

fn norm(v: [f32; 3]) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Why γ is not available at a requested time.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum InclinationLookupError {
    /// No IMU sample has arrived yet.
    #[error("no IMU data")]
    NoData,
    /// The newest IMU sample is older than the requested time by more than
    /// the allowed staleness.
    #[error("IMU data is stale: the newest sample is {age_s:.3} s older than the frame")]
    Stale {
        /// How far the newest sample lies before the requested time, s.
        age_s: f64,
    },
    /// The requested time lies before the oldest sample kept.
    #[error("the frame is {before_s:.3} s older than the IMU history kept")]
    BeforeHistory {
        /// How far before the oldest kept sample, s.
        before_s: f64,
    },
}

/// A bounded history of inclination estimates, to find γ at a radar frame's
/// acquisition time by linear interpolation.
#[derive(Debug, Clone)]
pub struct InclinationHistory {
    /// Oldest first, times increasing; never longer than `capacity`, which
    /// is reserved at construction (no allocation afterwards).
    entries: VecDeque<InclinationEstimate>,
    capacity: usize,
    stale_after_s: f64,
}

impl InclinationHistory {
    /// Room for `capacity` estimates (at 200 Hz, 400 keep 2 s); a frame
    /// later than the newest estimate by more than `stale_after_s` is stale.
    pub fn new(capacity: usize, stale_after_s: f64) -> Self {
        let capacity = capacity.max(2);
        Self {
            entries: VecDeque::with_capacity(capacity),
            capacity,
            stale_after_s,
        }
    }

    /// Adds the newest estimate (times must increase; an older one is
    /// ignored); when full, the oldest goes.
    pub fn push(&mut self, estimate: InclinationEstimate) {
        if self
            .newest()
            .is_some_and(|newest| estimate.t_s <= newest.t_s)
        {
            return;
        }
        if self.entries.len() == self.capacity {
            self.entries.pop_front();
        }
        self.entries.push_back(estimate);
    }

    /// Forgets everything (a new recording, a restarted sensor).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Replaces the kept estimates by `saved` (oldest first, as
    /// [`InclinationHistory::usable_from`] gives them); the newest
    /// `capacity` are kept.
    pub fn continue_from(&mut self, saved: impl IntoIterator<Item = InclinationEstimate>) {
        self.clear();
        for estimate in saved {
            self.push(estimate);
        }
    }

    /// Estimates kept at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// How far past the newest estimate a frame may lie, s.
    pub fn stale_after_s(&self) -> f64 {
        self.stale_after_s
    }

    /// The estimates a lookup at `t_s` or later can still use, oldest
    /// first: the newest one at or before `t_s` and every later one (all of
    /// them when none is that old).
    pub fn usable_from(&self, t_s: f64) -> impl ExactSizeIterator<Item = InclinationEstimate> + '_ {
        let first = self
            .entries
            .partition_point(|estimate| estimate.t_s <= t_s)
            .saturating_sub(1);
        self.entries.range(first..).copied()
    }

    /// The newest estimate kept.
    pub fn newest(&self) -> Option<InclinationEstimate> {
        self.entries.back().copied()
    }

    /// γ, rate and phase at time `t_s`: interpolated between the two
    /// estimates around it (phase of the nearer one); up to `stale_after_s`
    /// past the newest estimate, the newest one's γ extrapolated with its rate.
    pub fn at(&self, t_s: f64) -> Result<InclinationEstimate, InclinationLookupError> {
        let newest = self.newest().ok_or(InclinationLookupError::NoData)?;
        if t_s >= newest.t_s {
            let age_s = t_s - newest.t_s;
            if age_s > self.stale_after_s {
                return Err(InclinationLookupError::Stale { age_s });
            }
            return Ok(InclinationEstimate {
                t_s,
                gamma_rad: newest.gamma_rad + newest.rate_radps * age_s as f32,
                odometry: newest.odometry.map(|odometry| Odometry {
                    advance_m: odometry.advance_m + f64::from(odometry.velocity_mps) * age_s,
                    ..odometry
                }),
                ..newest
            });
        }
        let oldest = self.entries[0];
        if t_s < oldest.t_s {
            return Err(InclinationLookupError::BeforeHistory {
                before_s: oldest.t_s - t_s,
            });
        }
        // The first estimate later than t_s: oldest.t_s <= t_s < newest.t_s,
        // so it has one before it.
        let after_index = self.entries.partition_point(|estimate| estimate.t_s <= t_s);
        let (before, after) = (self.entries[after_index - 1], self.entries[after_index]);
        let weight = ((t_s - before.t_s) / (after.t_s - before.t_s)) as f32;
        let lerp = |a: f32, b: f32| a + (b - a) * weight;
        Ok(InclinationEstimate {
            t_s,
            gamma_rad: lerp(before.gamma_rad, after.gamma_rad),
            rate_radps: lerp(before.rate_radps, after.rate_radps),
            phase: if weight < 0.5 {
                before.phase
            } else {
                after.phase
            },
            odometry: match (before.odometry, after.odometry) {
                (Some(b), Some(a)) if a.epoch == b.epoch => Some(Odometry {
                    advance_m: b.advance_m + (a.advance_m - b.advance_m) * f64::from(weight),
                    velocity_mps: lerp(b.velocity_mps, a.velocity_mps),
                    epoch: a.epoch,
                }),
                (before, after) => {
                    if weight < 0.5 {
                        before
                    } else {
                        after
                    }
                }
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resting_at(t_s: f64, gamma_rad: f32, gy: f32) -> ImuSample {
        ImuSample {
            t_s,
            accel_mps2: [
                STANDARD_GRAVITY_MPS2 * gamma_rad.sin(),
                0.0,
                STANDARD_GRAVITY_MPS2 * gamma_rad.cos(),
            ],
            gyro_radps: [0.0, gy, 0.0],
        }
    }

    #[test]
    fn the_gyro_alone_tracks_a_rotation_during_acceleration() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        filter.update(&resting_at(0.0, 0.0, 0.0));
        // Nose up at 1 rad/s (gy = −1) for 0.2 s, with 8 m/s² of linear
        // acceleration: the accelerometer must be ignored.
        let mut estimate = InclinationEstimate::default();
        for step in 1..=40 {
            let mut sample = resting_at(step as f64 * 0.005, 0.0, -1.0);
            sample.accel_mps2[0] += 8.0;
            estimate = filter.update(&sample);
        }
        assert!(
            (estimate.gamma_rad - 0.2).abs() < 1e-4,
            "{}",
            estimate.gamma_rad
        );
        assert!((estimate.rate_radps - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_accelerometer_pulls_the_estimate_with_the_time_constant() {
        let config = ImuFilterConfig::default();
        let mut filter = InclinationFilter::new(config);
        let dt_s = 0.005;
        // Settled: a second at rest, well beyond the start-up mean.
        for step in 0..200 {
            filter.update(&resting_at(step as f64 * dt_s, 0.0, 0.0));
        }
        // The true γ jumps to 0.1 rad without gyro signal (a pure tilt the
        // gyro missed): after one time constant ~63 % of the step is corrected.
        let steps = (f64::from(config.time_constant_s) / dt_s).round() as usize;
        let mut estimate = InclinationEstimate::default();
        for step in 200..200 + steps {
            estimate = filter.update(&resting_at(step as f64 * dt_s, 0.1, 0.0));
        }
        let corrected = estimate.gamma_rad / 0.1;
        assert!((corrected - 0.632).abs() < 0.02, "{corrected}");
    }

    #[test]
    fn gyro_bias_is_estimated_at_rest_and_removed() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        for step in 0..400 {
            filter.update(&resting_at(step as f64 * 0.005, -0.35, 0.02));
        }
        assert!((filter.gyro_bias_radps() - 0.02).abs() < 1e-6);
        let estimate = filter.update(&resting_at(2.0, -0.35, 0.02));
        assert!(estimate.rate_radps.abs() < 1e-6);
        assert!((estimate.gamma_rad + 0.35).abs() < 1e-3);
    }

    /// IMU samples of a sensor 0.45 m up a tibia that swings about a fixed
    /// ankle, ψ(t) = 0.5·sin(2π·t), from finite differences of its position.
    fn pivoting_tibia(t_s: f64, tilt_rad: f64) -> (ImuSample, f32) {
        let h = 0.45;
        let psi = |t: f64| 0.5 * (std::f64::consts::TAU * t).sin();
        let position = |t: f64| [-h * psi(t).sin(), h * psi(t).cos()];
        let dt = 1e-4;
        let [before, now, after] = [t_s - dt, t_s, t_s + dt].map(position);
        let accel = [0, 1].map(|i| (after[i] - 2.0 * now[i] + before[i]) / (dt * dt));
        let force = [accel[0], accel[1] + f64::from(STANDARD_GRAVITY_MPS2)];
        let gamma = psi(t_s) + tilt_rad;
        let (sin_g, cos_g) = gamma.sin_cos();
        let rate = (psi(t_s + dt) - psi(t_s - dt)) / (2.0 * dt);
        let sample = ImuSample {
            t_s,
            accel_mps2: [
                (force[0] * cos_g + force[1] * sin_g) as f32,
                0.0,
                (-force[0] * sin_g + force[1] * cos_g) as f32,
            ],
            gyro_radps: [0.0, -rate as f32, 0.0],
        };
        (sample, gamma as f32)
    }

    #[test]
    fn removing_the_pivot_acceleration_keeps_gamma_on_track() {
        let tilt_rad = (-20f64).to_radians();
        let pivot = AnklePivot {
            sensor_height_m: 0.45,
            tilt_rad: tilt_rad as f32,
        };
        // Both start 10° off, as after a start in mid-gait.
        let worst_error_deg = |filter: &mut InclinationFilter| {
            let mut worst = 0f32;
            for step in 0..800 {
                let t_s = step as f64 * 0.005;
                let (mut sample, gamma) = pivoting_tibia(t_s, tilt_rad);
                if step == 0 {
                    sample.accel_mps2 =
                        [9.8 * (gamma + 0.17).sin(), 0.0, 9.8 * (gamma + 0.17).cos()];
                }
                let estimate = filter.update(&sample);
                if t_s > 1.0 {
                    worst = worst.max((estimate.gamma_rad - gamma).abs().to_degrees());
                }
            }
            worst
        };
        let config = ImuFilterConfig::default();
        let with_pivot =
            worst_error_deg(&mut InclinationFilter::new(config).with_ankle_pivot(pivot));
        let without = worst_error_deg(&mut InclinationFilter::new(config));
        assert!(
            with_pivot < 1.0,
            "{with_pivot}° with the pivot removed, {without}° without"
        );
        assert!(without > 5.0 * with_pivot, "{without}° without");
    }

    #[test]
    fn a_start_in_swing_is_replaced_by_the_first_trusted_accelerometer_samples() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        // The first sample is mid-swing: its specific force (3 g, pointing
        // anywhere) says nothing about gravity.
        let mut swing = resting_at(0.0, 2.5, 0.0);
        swing.accel_mps2 = swing.accel_mps2.map(|a| 3.0 * a);
        filter.update(&swing);
        // Then the sensor rests at −20°: within a few samples γ is there,
        // not one time constant (0.2 s) per e-fold later.
        let gamma = (-20f32).to_radians();
        let mut estimate = InclinationEstimate::default();
        for step in 1..=4 {
            estimate = filter.update(&resting_at(step as f64 * 0.005, gamma, 0.0));
        }
        assert!(
            (estimate.gamma_rad - gamma).abs() < 1e-4,
            "{}°",
            estimate.gamma_rad.to_degrees()
        );
    }

    #[test]
    fn the_start_up_mean_averages_the_accelerometer_noise() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        // Alternating ±0.1 rad accelerometer error about γ = 0: the first
        // 20 samples' mean is exact, where the time constant's gain alone
        // would still carry most of the first sample's error.
        let mut estimate = InclinationEstimate::default();
        for step in 0..20 {
            let error = if step % 2 == 0 { 0.1 } else { -0.1 };
            estimate = filter.update(&resting_at(step as f64 * 0.005, error, 0.0));
        }
        assert!(estimate.gamma_rad.abs() < 1e-5, "{}", estimate.gamma_rad);
    }

    #[test]
    fn fast_rotation_is_swing_with_hysteresis() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        let phase_at = |filter: &mut InclinationFilter, t_s: f64, gy: f32| {
            filter.update(&resting_at(t_s, 0.0, gy)).phase
        };
        assert_eq!(phase_at(&mut filter, 0.0, 0.0), GaitPhase::Stance);
        assert_eq!(phase_at(&mut filter, 0.005, -3.0), GaitPhase::Swing);
        assert_eq!(
            phase_at(&mut filter, 0.010, -1.5),
            GaitPhase::Swing,
            "hysteresis"
        );
        assert_eq!(phase_at(&mut filter, 0.015, -1.0), GaitPhase::Stance);
    }

    #[test]
    fn a_gap_restarts_from_the_accelerometer() {
        let mut filter = InclinationFilter::new(ImuFilterConfig::default());
        filter.update(&resting_at(0.0, 0.0, 0.0));
        let estimate = filter.update(&resting_at(5.0, 0.3, 0.0));
        assert!((estimate.gamma_rad - 0.3).abs() < 1e-6);
        assert_eq!(filter.restarts(), 1);
    }

    fn estimate(t_s: f64, gamma_rad: f32) -> InclinationEstimate {
        InclinationEstimate {
            t_s,
            gamma_rad,
            rate_radps: 1.0,
            phase: GaitPhase::Stance,
            odometry: None,
        }
    }

    #[test]
    fn history_interpolates_and_reports_missing_or_stale_data() {
        let mut history = InclinationHistory::new(4, 0.05);
        assert_eq!(history.at(0.0), Err(InclinationLookupError::NoData));
        for step in 0..10 {
            history.push(estimate(step as f64 * 0.01, step as f32 * 0.01));
        }
        // Kept: t = 0.06 … 0.09.
        let mid = history.at(0.075).unwrap();
        assert!((mid.gamma_rad - 0.075).abs() < 1e-6);
        let exact = history.at(0.06).unwrap();
        assert!((exact.gamma_rad - 0.06).abs() < 1e-6);
        let extrapolated = history.at(0.12).unwrap();
        assert!((extrapolated.gamma_rad - (0.09 + 0.03)).abs() < 1e-6);
        assert!(matches!(
            history.at(0.2),
            Err(InclinationLookupError::Stale { age_s }) if (age_s - 0.11).abs() < 1e-9
        ));
        assert!(matches!(
            history.at(0.01),
            Err(InclinationLookupError::BeforeHistory { .. })
        ));
        history.clear();
        assert_eq!(history.at(0.07), Err(InclinationLookupError::NoData));
    }

    #[test]
    fn history_ignores_estimates_that_go_back_in_time() {
        let mut history = InclinationHistory::new(8, 0.05);
        history.push(estimate(1.0, 0.1));
        history.push(estimate(0.5, 0.9));
        assert_eq!(history.newest().unwrap().t_s, 1.0);
    }

    #[test]
    fn a_full_history_drops_its_oldest_and_still_interpolates() {
        let mut history = InclinationHistory::new(3, 0.05);
        for step in 0..5 {
            history.push(estimate(f64::from(step) * 0.1, step as f32));
        }
        // 0.2, 0.3 and 0.4 are kept.
        assert!(matches!(
            history.at(0.15),
            Err(InclinationLookupError::BeforeHistory { before_s }) if (before_s - 0.05).abs() < 1e-9
        ));
        for (t_s, gamma_rad) in [(0.2, 2.0), (0.25, 2.5), (0.35, 3.5)] {
            let found = history.at(t_s).unwrap().gamma_rad;
            assert!((found - gamma_rad).abs() < 1e-5, "{t_s}: {found}");
        }
        assert_eq!(history.newest().unwrap().t_s, 0.4);
    }
}
