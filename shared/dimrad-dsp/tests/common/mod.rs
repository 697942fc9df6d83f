//! Hand-built raw ADC cubes of point scatterers, straight from the signal
//! model of conventions §2, for the chain's tests and benchmark.
#![allow(dead_code)] // each test binary uses its own part of the helper

use std::f64::consts::PI;

use dimrad_core::dca1000::RawCube;
use dimrad_core::radar_config::RadarConfig;
use num_complex::Complex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The shipped Table I profile.
pub const TABLE_I_CFG: &str = include_str!("../../../../config/iwr1642_dimrad.cfg");

/// c for the simulated waves: 3e8 exactly, as the SDK (and so the chain)
/// scales ranges; with the physical c every range would be 0.07 % long.
const C_M_PER_S: f64 = 3.0e8;

/// The Table I radar configuration.
pub fn table_i() -> RadarConfig {
    RadarConfig::parse(TABLE_I_CFG, "iwr1642_dimrad.cfg").unwrap()
}

/// A far-field point scatterer.
#[derive(Debug, Clone, Copy)]
pub struct Scatterer {
    /// Range, m.
    pub range_m: f64,
    /// Elevation θ, degrees, positive up.
    pub angle_deg: f64,
    /// Radial velocity, m/s, positive receding.
    pub velocity_mps: f64,
    /// Amplitude per ADC sample, counts.
    pub amplitude: f64,
    /// Carrier phase, rad.
    pub phase_rad: f64,
}

impl Scatterer {
    /// A stationary scatterer of 1000 counts.
    pub fn at(range_m: f64, angle_deg: f64) -> Self {
        Self {
            range_m,
            angle_deg,
            velocity_mps: 0.0,
            amplitude: 1000.0,
            phase_rad: 0.3,
        }
    }

    /// This scatterer moving at `velocity_mps`.
    pub fn moving(self, velocity_mps: f64) -> Self {
        Self {
            velocity_mps,
            ..self
        }
    }
}

/// The complex noise RMS per sample that gives `snr_db` per ADC sample for
/// a scatterer of `amplitude` counts.
pub fn noise_rms_for(amplitude: f64, snr_db: f64) -> f64 {
    amplitude / 10f64.powf(snr_db / 20.0)
}

/// One frame of `radar` with `scatterers`, complex Gaussian noise of
/// `noise_rms` counts per sample (seeded), rounded to i16.
///
/// Sample n of chirp c (loop l, TX slot tx) on RX rx, virtual channel
/// k = N_rx·tx + rx: Σ A·exp(j(2π f_b n/f_s + π k sin θ + 4π v c T_ch/λ + φ)),
/// f_b = 2SR/c.
pub fn synthesize(
    radar: &RadarConfig,
    scatterers: &[Scatterer],
    noise_rms: f64,
    seed: u64,
) -> RawCube {
    let layout = radar.raw_frame_layout().unwrap();
    let derived = radar.derived();
    let wavelength_m = C_M_PER_S / derived.start_frequency_hz;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cube = RawCube::new(layout);
    let component_sigma = noise_rms / 2f64.sqrt();
    for chirp in 0..layout.chirps_per_frame() {
        let tx = chirp % layout.tx_channels();
        let t_c = chirp as f64 * derived.chirp_period_s;
        for rx in 0..layout.rx_channels() {
            let k = (layout.rx_channels() * tx + rx) as f64;
            for (n, sample) in cube.chirp_mut(chirp, rx).iter_mut().enumerate() {
                let mut value = Complex::new(0.0, 0.0);
                for s in scatterers {
                    let beat_hz = 2.0 * derived.slope_hz_per_s * s.range_m / C_M_PER_S;
                    let phase = 2.0 * PI * beat_hz * n as f64 / derived.sample_rate_hz
                        + PI * k * s.angle_deg.to_radians().sin()
                        + 4.0 * PI * s.velocity_mps * t_c / wavelength_m
                        + s.phase_rad;
                    value += Complex::from_polar(s.amplitude, phase);
                }
                value += Complex::new(gaussian(&mut rng), gaussian(&mut rng)) * component_sigma;
                *sample = Complex::new(quantise(value.re), quantise(value.im));
            }
        }
    }
    cube
}

/// A standard normal variate (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn quantise(value: f64) -> i16 {
    value
        .round()
        .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}
