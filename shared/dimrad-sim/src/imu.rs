//! The IMU on the radar plate: specific force and angular rate in the
//! sensor frame (conventions §1, §3.4), with white noise, a constant bias
//! and a bias random walk.
//!
//! Sensor frame: x along the boresight b = (cos γ, sin γ), z up
//! perpendicular to it u = (−sin γ, cos γ), y to the walker's left. The
//! specific force is f = a + g·ŷ (world), so at rest f = (g sin γ, 0, g cos γ)
//! and γ = atan2(ax, az); a nose-up pitch rate is a rotation about −y:
//! gy = −dγ/dt.
//!
//! ```
//! use dimrad_sim::gait::RadarPose;
//! use dimrad_sim::imu::ideal_sample;
//!
//! let resting = RadarPose { position_m: [0.0, 0.45], gamma_rad: (-20f64).to_radians() };
//! let sample = ideal_sample(&resting, 0.0);
//! assert!((sample.accel_mps2[0].atan2(sample.accel_mps2[2]).to_degrees() + 20.0).abs() < 1e-6);
//! assert!(sample.gyro_radps[1].abs() < 1e-9);
//! ```

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::gait::Trajectory;
use dimrad_core::imu::ImuSample;

use crate::params::ImuParams;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.80665;

/// Step of the central differences for velocity and angular rate, s.
const RATE_STEP_S: f64 = 1e-4;
/// Step of the second difference for acceleration, s.
const ACCEL_STEP_S: f64 = 1e-3;

/// One simulated IMU sample in double precision (conventions §3.4); the
/// sensor delivers it as an [`ImuSample`] ([`SimulatedImuSample::to_sample`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedImuSample {
    /// Time on the radar frame clock, s.
    pub t_s: f64,
    /// Specific force (ax, ay, az) in the sensor frame, m/s².
    pub accel_mps2: [f64; 3],
    /// Angular rate (gx, gy, gz) about the sensor axes, rad/s.
    pub gyro_radps: [f64; 3],
}

impl SimulatedImuSample {
    /// The sample as the sensor delivers it (single precision).
    pub fn to_sample(&self) -> ImuSample {
        ImuSample {
            t_s: self.t_s,
            accel_mps2: self.accel_mps2.map(|a| a as f32),
            gyro_radps: self.gyro_radps.map(|g| g as f32),
        }
    }
}

/// The noise-free sample of a sensor moving along `trajectory`, at `t_s`.
pub fn ideal_sample(trajectory: &dyn Trajectory, t_s: f64) -> SimulatedImuSample {
    let [before, now, after] =
        [t_s - ACCEL_STEP_S, t_s, t_s + ACCEL_STEP_S].map(|t| trajectory.pose(t));
    let accel_world = [0, 1].map(|axis| {
        (after.position_m[axis] - 2.0 * now.position_m[axis] + before.position_m[axis])
            / (ACCEL_STEP_S * ACCEL_STEP_S)
    });
    let force = [accel_world[0], accel_world[1] + GRAVITY_MPS2];
    let (sin_g, cos_g) = now.gamma_rad.sin_cos();
    let gamma_rate_radps = (trajectory.pose(t_s + RATE_STEP_S).gamma_rad
        - trajectory.pose(t_s - RATE_STEP_S).gamma_rad)
        / (2.0 * RATE_STEP_S);
    SimulatedImuSample {
        t_s,
        accel_mps2: [
            force[0] * cos_g + force[1] * sin_g,
            0.0,
            -force[0] * sin_g + force[1] * cos_g,
        ],
        gyro_radps: [0.0, -gamma_rate_radps, 0.0],
    }
}

/// Generates the IMU samples of a recording one after another, adding the
/// sensor errors of [`ImuParams`].
#[derive(Debug, Clone)]
pub struct ImuSimulator<R> {
    params: ImuParams,
    rng: R,
    accel_bias_mps2: [f64; 3],
    gyro_bias_radps: [f64; 3],
    next_index: u64,
}

impl<R: Rng> ImuSimulator<R> {
    /// A sensor whose constant biases are drawn from `rng`, which then
    /// drives its noise and drift.
    pub fn new(params: &ImuParams, mut rng: R) -> Self {
        let accel_bias_mps2 = [0; 3].map(|_| params.accel_bias_sd_mps2 * normal(&mut rng));
        let gyro_bias_radps = [0; 3].map(|_| params.gyro_bias_sd_radps * normal(&mut rng));
        Self {
            params: params.clone(),
            rng,
            accel_bias_mps2,
            gyro_bias_radps,
            next_index: 0,
        }
    }

    /// Time of the next sample, s (sample i at i / rate).
    pub fn next_t_s(&self) -> f64 {
        self.next_index as f64 / self.params.rate_hz
    }

    /// The next sample along `trajectory`; the bias walks one sample period.
    pub fn next_sample(&mut self, trajectory: &dyn Trajectory) -> SimulatedImuSample {
        let mut sample = ideal_sample(trajectory, self.next_t_s());
        let rng = &mut self.rng;
        let p = &self.params;
        let sqrt_dt = (1.0 / p.rate_hz).sqrt();
        for axis in 0..3 {
            sample.accel_mps2[axis] +=
                self.accel_bias_mps2[axis] + p.accel_noise_sd_mps2 * normal(rng);
            sample.gyro_radps[axis] +=
                self.gyro_bias_radps[axis] + p.gyro_noise_sd_radps * normal(rng);
            self.accel_bias_mps2[axis] += p.accel_bias_walk_mps2_per_sqrt_s * sqrt_dt * normal(rng);
            self.gyro_bias_radps[axis] += p.gyro_bias_walk_radps_per_sqrt_s * sqrt_dt * normal(rng);
        }
        self.next_index += 1;
        sample
    }
}

fn normal(rng: &mut impl Rng) -> f64 {
    StandardNormal.sample(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::{Gait, RadarPose};
    use crate::params::WalkerParams;

    #[test]
    fn at_rest_the_accelerometer_gives_gamma_and_gravity() {
        for gamma_deg in [-60.0, -20.0, 0.0, 15.0_f64] {
            let pose = RadarPose {
                position_m: [1.0, 0.4],
                gamma_rad: gamma_deg.to_radians(),
            };
            let [ax, ay, az] = ideal_sample(&pose, 0.3).accel_mps2;
            assert!((ax.atan2(az).to_degrees() - gamma_deg).abs() < 1e-6);
            assert!(ay == 0.0 && ((ax * ax + az * az).sqrt() - GRAVITY_MPS2).abs() < 1e-6);
        }
    }

    #[test]
    fn integrating_minus_gy_recovers_gamma_while_walking() {
        let gait = Gait::new(&WalkerParams::default()).unwrap();
        let dt_s = 1.0 / 200.0;
        let mut integrated_rad = gait.pose(0.0).gamma_rad;
        let mut previous = -ideal_sample(&gait, 0.0).gyro_radps[1];
        for i in 1..=400 {
            let t_s = i as f64 * dt_s;
            let rate = -ideal_sample(&gait, t_s).gyro_radps[1];
            integrated_rad += 0.5 * (rate + previous) * dt_s;
            previous = rate;
            let error_deg = (integrated_rad - gait.pose(t_s).gamma_rad).to_degrees();
            assert!(error_deg.abs() < 0.2, "t = {t_s} s: {error_deg}°");
        }
    }

    #[test]
    fn noisy_samples_scatter_around_the_ideal_ones() {
        let pose = RadarPose {
            position_m: [0.0, 0.45],
            gamma_rad: -0.3,
        };
        let params = ImuParams::default();
        let rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let mut imu = ImuSimulator::new(&params, rng);
        let samples: Vec<_> = (0..400).map(|_| imu.next_sample(&pose)).collect();
        assert_eq!(samples[399].t_s, 399.0 / 200.0);
        let mean_gx = samples.iter().map(|s| s.gyro_radps[0]).sum::<f64>() / 400.0;
        assert!(mean_gx.abs() < 5.0 * params.gyro_bias_sd_radps);
        assert!(samples
            .windows(2)
            .any(|w| w[0].gyro_radps[0] != w[1].gyro_radps[0]));
    }
}
