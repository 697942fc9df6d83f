//! The raw ADC synthesis checked against first principles: plain DFTs
//! written here (not the simulator's arithmetic) must find a point target at
//! the range bin f_b · N / f_s and the angle θ it was placed at, the phase
//! step between chirps must be the Doppler 4π v ΔT / λ, and the echo power
//! must fall as 1/R⁴.

use std::f64::consts::PI;

use dimrad_core::dca1000::RawCube;
use dimrad_core::radar_config::{RadarConfig, PHYSICAL_SPEED_OF_LIGHT_M_PER_S};
use dimrad_sim::gait::{RadarPose, Trajectory};
use dimrad_sim::params::RadarSimParams;
use dimrad_sim::radar::{AdcSynthesizer, Echo};
use num_complex::Complex;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A small profile: 64 samples at 2 Msps, 60 MHz/µs from 77 GHz, ADC start
/// 5 µs, T_ch = 7 + 40 µs, TX1/TX2 TDM, 2 loops, 4 RX.
const TINY_CFG: &str = "\
channelCfg 15 3 0
adcCfg 2 1
profileCfg 0 77 7 5 40 0 0 60 1 64 2000 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 2
frameCfg 0 1 2 0 100 1 0
";

const SAMPLES: usize = 64;
const SAMPLE_RATE_HZ: f64 = 2e6;
const SLOPE_HZ_PER_S: f64 = 60e12;
const CHIRP_PERIOD_S: f64 = 47e-6;
const START_HZ: f64 = 77e9;

fn synthesizer(noise: bool) -> (AdcSynthesizer, RawCube) {
    let config = RadarConfig::parse(TINY_CFG, "tiny.cfg").unwrap();
    let params = RadarSimParams {
        snr_db: 40.0,
        thermal_noise: noise,
        ..RadarSimParams::default()
    };
    let synthesizer = AdcSynthesizer::new(&config, &params).unwrap();
    let cube = RawCube::new(synthesizer.layout());
    (synthesizer, cube)
}

const RADAR: RadarPose = RadarPose {
    position_m: [0.0, 0.5],
    gamma_rad: 0.0,
};

/// A 1 m² point at `range_m`, elevation `theta_rad` from the boresight of
/// `RADAR`, moving radially at `velocity_mps`.
fn point(range_m: f64, theta_rad: f64, velocity_mps: f64) -> Echo {
    let (sin, cos) = theta_rad.sin_cos();
    Echo {
        position_m: [range_m * cos, 0.5 + range_m * sin, 0.0],
        velocity_mps: [velocity_mps * cos, velocity_mps * sin, 0.0],
        amplitude: Complex::new(1.0, 0.0),
    }
}

fn synthesize(echoes: &[Echo], trajectory: &dyn Trajectory, noise: bool) -> RawCube {
    let (mut synthesizer, mut cube) = synthesizer(noise);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let stats = synthesizer.synthesize(0.0, trajectory, echoes, &mut rng, &mut cube);
    assert_eq!(stats.clipped_values, 0);
    cube
}

/// The plain O(N²) DFT of `x` at fractional bin `k` of an `n_fft`-point grid.
fn dft_at(x: &[Complex<f64>], k: f64, n_fft: usize) -> Complex<f64> {
    x.iter()
        .enumerate()
        .map(|(n, &v)| v * Complex::from_polar(1.0, -2.0 * PI * k * n as f64 / n_fft as f64))
        .sum()
}

/// The bin of the largest magnitude among `n_fft` bins (zero-padded DFT).
fn peak_bin(x: &[Complex<f64>], n_fft: usize) -> usize {
    (0..n_fft)
        .max_by(|&a, &b| {
            let pa = dft_at(x, a as f64, n_fft).norm_sqr();
            let pb = dft_at(x, b as f64, n_fft).norm_sqr();
            pa.total_cmp(&pb)
        })
        .unwrap()
}

fn channel(cube: &RawCube, loop_index: usize, k: usize) -> Vec<Complex<f64>> {
    cube.virtual_channel(loop_index, k)
        .iter()
        .map(|v| Complex::new(f64::from(v.re), f64::from(v.im)))
        .collect()
}

fn beat_bin(range_m: f64) -> f64 {
    2.0 * SLOPE_HZ_PER_S * range_m / PHYSICAL_SPEED_OF_LIGHT_M_PER_S * SAMPLES as f64
        / SAMPLE_RATE_HZ
}

#[test]
fn a_point_target_peaks_at_its_range_bin_and_angle() {
    const RANGE_FFT: usize = 8 * SAMPLES;
    const ANGLE_FFT: usize = 256;
    for (range_m, theta_deg) in [(2.0, 20.0), (3.3, -35.0), (1.2, 0.0)] {
        let theta_rad = f64::to_radians(theta_deg);
        let cube = synthesize(&[point(range_m, theta_rad, 0.0)], &RADAR, false);

        let expected_bin = beat_bin(range_m) * 8.0;
        let bin = peak_bin(&channel(&cube, 0, 0), RANGE_FFT);
        assert!(
            (bin as f64 - expected_bin).abs() <= 1.0,
            "{range_m} m: peak bin {bin}, expected {expected_bin:.2}"
        );

        // Angle DFT over the 8 virtual channels at the target's range bin.
        let snapshot: Vec<_> = (0..8)
            .map(|k| dft_at(&channel(&cube, 1, k), bin as f64, RANGE_FFT))
            .collect();
        let angle_bin = peak_bin(&snapshot, ANGLE_FFT);
        let cycles_per_element = (angle_bin as f64 / ANGLE_FFT as f64 + 0.5).rem_euclid(1.0) - 0.5;
        let found_deg = (2.0 * cycles_per_element).asin().to_degrees();
        assert!(
            (found_deg - theta_deg).abs() < 1.0,
            "{theta_deg}°: found {found_deg:.2}°"
        );
    }
}

/// Phase of channel `k` of loop `loop_index` at the target's range bin.
fn phase_at_range(cube: &RawCube, loop_index: usize, k: usize, range_m: f64) -> f64 {
    dft_at(&channel(cube, loop_index, k), beat_bin(range_m), SAMPLES).arg()
}

fn wrap(angle_rad: f64) -> f64 {
    angle_rad.sin().atan2(angle_rad.cos())
}

#[test]
fn the_phase_step_between_chirps_is_the_doppler_of_the_target() {
    let wavelength_m = PHYSICAL_SPEED_OF_LIGHT_M_PER_S / START_HZ;
    let range_m = 2.0;
    for velocity_mps in [1.0, -2.5] {
        let cube = synthesize(&[point(range_m, 0.0, velocity_mps)], &RADAR, false);
        // TX1 → TX2 in one loop: ΔT = T_ch; same TX, next loop: ΔT = 2 T_ch.
        for (a, b, dt_s) in [
            ((0, 0), (0, 4), CHIRP_PERIOD_S),
            ((0, 1), (1, 1), 2.0 * CHIRP_PERIOD_S),
            ((0, 6), (1, 6), 2.0 * CHIRP_PERIOD_S),
        ] {
            let step = wrap(
                phase_at_range(&cube, b.0, b.1, range_m) - phase_at_range(&cube, a.0, a.1, range_m),
            );
            let expected = 4.0 * PI * velocity_mps * dt_s / wavelength_m;
            assert!(
                (step - expected).abs() < 0.02 * expected.abs(),
                "v = {velocity_mps} m/s, ΔT = {dt_s} s: step {step:.5} rad, expected {expected:.5}"
            );
        }
    }
}

/// A radar walking toward a static target sees the same Doppler as a target
/// approaching a static radar.
#[test]
fn the_radar_s_own_motion_makes_doppler() {
    struct Walking;
    impl Trajectory for Walking {
        fn pose(&self, t_s: f64) -> RadarPose {
            RadarPose {
                position_m: [1.5 * t_s, 0.5],
                gamma_rad: 0.0,
            }
        }
    }
    let moving_radar = synthesize(&[point(2.0, 0.0, 0.0)], &Walking, false);
    let moving_target = synthesize(&[point(2.0, 0.0, -1.5)], &RADAR, false);
    for k in [0, 4] {
        let a = phase_at_range(&moving_radar, 1, k, 2.0) - phase_at_range(&moving_radar, 0, k, 2.0);
        let b =
            phase_at_range(&moving_target, 1, k, 2.0) - phase_at_range(&moving_target, 0, k, 2.0);
        assert!((wrap(a) - wrap(b)).abs() < 1e-6, "{a} vs {b}");
        assert!(wrap(a) < -0.1);
    }
}

fn energy(cube: &RawCube) -> f64 {
    cube.as_slice()
        .iter()
        .map(|v| f64::from(v.re).powi(2) + f64::from(v.im).powi(2))
        .sum()
}

#[test]
fn echo_power_falls_as_the_fourth_power_of_range() {
    let near = energy(&synthesize(&[point(1.0, 0.0, 0.0)], &RADAR, false));
    let far = energy(&synthesize(&[point(2.0, 0.0, 0.0)], &RADAR, false));
    let farther = energy(&synthesize(&[point(4.0, 0.0, 0.0)], &RADAR, false));
    assert!((near / far / 16.0 - 1.0).abs() < 0.01, "{}", near / far);
    assert!(
        (far / farther / 16.0 - 1.0).abs() < 0.01,
        "{}",
        far / farther
    );
}

#[test]
fn the_per_sample_snr_at_the_reference_range_is_the_configured_one() {
    let samples = (SAMPLES * 4 * 4) as f64;
    let signal = energy(&synthesize(&[point(1.0, 0.0, 0.0)], &RADAR, false)) / samples;
    let noise = energy(&synthesize(&[], &RADAR, true)) / samples;
    let snr_db = 10.0 * (signal / noise).log10();
    assert!((snr_db - 40.0).abs() < 0.5, "{snr_db} dB");
    let noise_rms = noise.sqrt();
    assert!((noise_rms - 20.0).abs() < 1.0, "{noise_rms}");
}

#[test]
fn nothing_behind_the_radar_and_nothing_beyond_the_maximum_range() {
    let behind = Echo {
        position_m: [-2.0, 0.5, 0.0],
        ..point(2.0, 0.0, 0.0)
    };
    // f_b = f_s at c · f_s / (2 S) = 5 m.
    assert_eq!(
        energy(&synthesize(&[behind, point(5.2, 0.0, 0.0)], &RADAR, false)),
        0.0
    );
}
