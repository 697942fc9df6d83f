//! The chain on hand-built cubes: accuracy, resolution, the stationary
//! filter, false alarms, and the fast path against the full 3D FFT.

mod common;

use common::{noise_rms_for, synthesize, table_i, Scatterer};
use dimrad_core::dca1000::RawCube;
use dimrad_dsp::{DiagnosticsOff, DspChain, DspConfig, RadarTarget};
use num_complex::Complex;

fn chain() -> DspChain {
    DspChain::new(&table_i(), &DspConfig::default()).unwrap()
}

/// A chain with the buffers of its diagnostic outputs.
fn diagnostic_chain() -> DspChain {
    let config = DspConfig {
        diagnostics: true,
        ..DspConfig::default()
    };
    DspChain::new(&table_i(), &config).unwrap()
}

fn range_resolution_m() -> f64 {
    table_i().derived().range_resolution_m
}

/// The strongest target within 10 cm of `range_m`, if any.
fn target_near(targets: &[RadarTarget], range_m: f64, angle_deg: f64) -> Option<RadarTarget> {
    targets
        .iter()
        .filter(|t| (f64::from(t.range_m) - range_m).abs() < 0.1)
        .filter(|t| (f64::from(t.angle_rad).to_degrees() - angle_deg).abs() < 8.0)
        .copied()
        .next()
}

#[test]
fn a_single_scatterer_is_found_within_a_quarter_range_resolution_and_1_5_degrees() {
    let radar = table_i();
    let mut chain = chain();
    let cases = [
        (0.5, 0.0),
        (1.23, 25.0),
        (2.0, -10.0),
        (2.71, 7.3),
        (3.3, -35.0),
        (4.14, 12.5),
        (5.2, 40.0),
        (1.77, -48.0),
    ];
    for (seed, &(range_m, angle_deg)) in cases.iter().enumerate() {
        let scatterer = Scatterer::at(range_m, angle_deg);
        let cube = synthesize(
            &radar,
            &[scatterer],
            noise_rms_for(1000.0, 20.0),
            seed as u64,
        );
        let targets = chain.process(cube.view(), None);
        // No range or angle sidelobe, no false alarm: one target.
        assert_eq!(targets.len(), 1, "{range_m} m, {angle_deg}°: {targets:?}");
        let strongest = targets.as_slice()[0];
        let range_error_m = f64::from(strongest.range_m) - range_m;
        let angle_error_deg = f64::from(strongest.angle_rad).to_degrees() - angle_deg;
        assert!(
            range_error_m.abs() < range_resolution_m() / 4.0,
            "{range_m} m, {angle_deg}°: range error {range_error_m:.4} m"
        );
        assert!(
            angle_error_deg.abs() < 1.5,
            "{range_m} m, {angle_deg}°: angle error {angle_error_deg:.2}°"
        );
        assert!(strongest.snr_db > 40.0, "{strongest:?}");
    }
}

#[test]
fn the_sign_of_the_angle_follows_the_conventions_on_a_cube_built_by_hand() {
    // Range bin 64 exactly (1.5 m) on every channel, channel k advanced by
    // +π·k·sin 30° = +k·π/2: a target 30° up.
    let radar = table_i();
    let layout = radar.raw_frame_layout().unwrap();
    let mut cube = RawCube::new(layout);
    for loop_index in 0..layout.loops() {
        for k in 0..layout.virtual_channels() {
            for (n, sample) in cube
                .virtual_channel_mut(loop_index, k)
                .iter_mut()
                .enumerate()
            {
                let phase = 2.0 * std::f64::consts::PI * 64.0 * n as f64 / 256.0
                    + std::f64::consts::FRAC_PI_2 * k as f64;
                let value = Complex::from_polar(1000.0, phase);
                *sample = Complex::new(value.re.round() as i16, value.im.round() as i16);
            }
        }
    }
    let mut chain = chain();
    let strongest = chain.process(cube.view(), None).as_slice()[0];
    assert!((strongest.range_m - 1.5).abs() < 0.005, "{strongest:?}");
    assert!(
        (strongest.angle_rad.to_degrees() - 30.0).abs() < 1.0,
        "{strongest:?}"
    );
}

#[test]
fn two_scatterers_beyond_the_range_resolution_are_both_found() {
    // Hann doubles the main lobe: 2.5 range resolutions (10.4 cm) apart.
    let radar = table_i();
    let separation_m = 2.5 * range_resolution_m();
    let scene = [
        Scatterer::at(2.0, 5.0),
        Scatterer::at(2.0 + separation_m, 5.0),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 20.0), 11);
    let mut chain = chain();
    let targets = chain.process(cube.view(), None).as_slice().to_vec();
    for scatterer in scene {
        let found = targets
            .iter()
            .any(|t| (f64::from(t.range_m) - scatterer.range_m).abs() < range_resolution_m() / 2.0);
        assert!(found, "{scatterer:?} not in {targets:?}");
    }
}

#[test]
fn two_scatterers_beyond_the_angular_resolution_are_both_found() {
    // The 8-channel array resolves about 1.78/8 rad = 12.7°: 22° apart.
    let radar = table_i();
    let scene = [Scatterer::at(2.5, -10.0), Scatterer::at(2.5, 12.0)];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 20.0), 12);
    let mut chain = chain();
    let targets = chain.process(cube.view(), None).as_slice().to_vec();
    for scatterer in scene {
        let found = targets.iter().any(|t| {
            (f64::from(t.range_m) - 2.5).abs() < 0.02
                && (f64::from(t.angle_rad).to_degrees() - scatterer.angle_deg).abs() < 2.0
        });
        assert!(found, "{scatterer:?} not in {targets:?}");
    }
}

/// At 2 m/s the TDM loop phase turns 0.83 rad per loop, 1.05 turns over
/// the 8 loops: the loop sum lands next to the first null of the Doppler
/// response, 26 dB down. At 0 dB SNR per sample (≈ 29 dB for a stationary
/// target after integration) that is below the CFAR threshold.
#[test]
fn a_target_moving_at_2_mps_is_absent_unless_the_host_velocity_matches() {
    let radar = table_i();
    let still = Scatterer::at(2.0, 0.0);
    let moving = Scatterer::at(3.0, 10.0).moving(2.0);
    let cube = synthesize(&radar, &[still, moving], noise_rms_for(1000.0, 0.0), 21);
    let mut chain = chain();

    let targets = chain.process(cube.view(), None).as_slice().to_vec();
    assert!(target_near(&targets, 2.0, 0.0).is_some(), "{targets:?}");
    assert!(target_near(&targets, 3.0, 10.0).is_none(), "{targets:?}");

    let targets = chain.process(cube.view(), Some(2.0)).as_slice().to_vec();
    let found = target_near(&targets, 3.0, 10.0).expect("moving target with compensation");
    assert!(
        (found.angle_rad.to_degrees() - 10.0).abs() < 1.5,
        "{found:?}"
    );
    assert!(target_near(&targets, 2.0, 0.0).is_none(), "{targets:?}");
}

/// TX2's chirps start one chirp period after TX1's, so a point whose range
/// changes (every point, seen from a walking leg) shows TX2's array
/// positions a phase step that reads as an angle: 0.7° per m/s without the
/// correction, which the chain measures at each range bin from its loops.
#[test]
fn an_angle_is_unbiased_while_the_range_changes_within_the_zero_doppler_bin() {
    let radar = table_i();
    let mut chain = chain();
    let mut diagnostic = diagnostic_chain();
    for (seed, (velocity_mps, angle_deg)) in [(-0.8, 12.0), (-0.5, -25.0), (0.6, 35.0), (-0.9, 0.0)]
        .into_iter()
        .enumerate()
    {
        let scatterer = Scatterer::at(2.2, angle_deg).moving(velocity_mps);
        let cube = synthesize(
            &radar,
            &[scatterer],
            noise_rms_for(1000.0, 20.0),
            seed as u64,
        );
        for targets in [
            chain.process(cube.view(), None).as_slice().to_vec(),
            diagnostic
                .process_full(cube.view(), None)
                .unwrap()
                .as_slice()
                .to_vec(),
        ] {
            let found = target_near(&targets, 2.2, angle_deg).expect("the scatterer");
            let error_deg = f64::from(found.angle_rad).to_degrees() - angle_deg;
            assert!(
                error_deg.abs() < 0.1,
                "{velocity_mps} m/s at {angle_deg}°: {error_deg:+.3}°"
            );
        }
    }
}

#[test]
fn the_fast_zero_doppler_path_equals_the_full_fft_path() {
    let radar = table_i();
    let scene = [
        Scatterer::at(1.1, -20.0),
        Scatterer::at(2.4, 5.0).moving(0.4),
        Scatterer::at(3.9, 30.0).moving(-1.5),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 10.0), 31);
    let mut chain = diagnostic_chain();
    for velocity in [None, Some(0.4), Some(-1.5)] {
        let fast_targets = chain.process(cube.view(), velocity).clone();
        let fast = chain.stationary_slice().to_vec();
        let full_targets = chain.process_full(cube.view(), velocity).unwrap().clone();
        let full = chain.stationary_slice();
        let peak = fast.iter().map(|x| x.norm()).fold(0.0, f32::max);
        for (a, b) in fast.iter().zip(full) {
            assert!((a - b).norm() <= 1e-3 * peak, "{a} vs {b} (peak {peak})");
        }
        assert_eq!(fast_targets.len(), full_targets.len());
        for (a, b) in fast_targets.iter().zip(&full_targets) {
            assert!(
                (a.range_m - b.range_m).abs() < 1e-4 && (a.angle_rad - b.angle_rad).abs() < 1e-4
            );
        }
    }
}

#[test]
fn the_full_path_puts_a_moving_target_in_its_doppler_bin() {
    // v = k·v_res,TDM lands exactly in Doppler bin k; v_res,TDM = 1.90 m/s.
    let radar = table_i();
    let v_res = radar.derived().velocity_resolution_tdm_mps;
    let cube = synthesize(&radar, &[Scatterer::at(2.0, 0.0).moving(v_res)], 0.0, 0);
    let mut chain = diagnostic_chain();
    chain.process_full(cube.view(), None).unwrap();
    let bins = chain.range_bins();
    let loops = 8;
    let range_bin = (2.0 / chain.range_of_bin_m(1.0)).round() as usize;
    let doppler = &chain.range_doppler_map().unwrap()[range_bin * loops..(range_bin + 1) * loops];
    let strongest = (0..loops)
        .max_by(|&a, &b| doppler[a].norm().total_cmp(&doppler[b].norm()))
        .unwrap();
    assert_eq!(strongest, 1);
    assert_eq!(
        chain.range_doppler_angle().unwrap().len(),
        loops * bins * chain.angle_bins()
    );
}

#[test]
fn a_chain_without_diagnostics_has_none_of_their_outputs_and_the_same_targets() {
    let radar = table_i();
    let cube = synthesize(
        &radar,
        &[Scatterer::at(1.5, 10.0), Scatterer::at(2.5, -15.0)],
        noise_rms_for(1000.0, 15.0),
        43,
    );
    let mut plain = chain();
    let mut diagnostic = diagnostic_chain();
    assert!(!plain.has_diagnostics() && diagnostic.has_diagnostics());
    assert_eq!(
        plain.process(cube.view(), None).as_slice(),
        diagnostic.process(cube.view(), None).as_slice()
    );
    assert!(!plain.targets().is_empty());
    assert_eq!(
        plain.process_full(cube.view(), None).unwrap_err(),
        DiagnosticsOff
    );
    assert!(plain.range_angle_map().is_err());
    assert!(plain.range_doppler_map().is_err() && plain.range_doppler_angle().is_err());
    assert!(DiagnosticsOff
        .to_string()
        .contains("[dsp] diagnostics = true"));
}

#[test]
fn the_range_angle_map_peaks_at_the_target() {
    let radar = table_i();
    let cube = synthesize(
        &radar,
        &[Scatterer::at(3.0, -20.0)],
        noise_rms_for(1000.0, 20.0),
        41,
    );
    let mut chain = diagnostic_chain();
    chain.process(cube.view(), None);
    let profile_peak = (0..chain.range_bins())
        .max_by(|&a, &b| chain.range_profile()[a].total_cmp(&chain.range_profile()[b]))
        .unwrap();
    let map = chain.range_angle_map().unwrap();
    let (mut best, mut best_db) = ((0, 0), f32::NEG_INFINITY);
    for row in 0..map.range_bins() {
        for column in 0..map.angle_bins() {
            if map.power_db(row, column) > best_db {
                (best, best_db) = ((row, column), map.power_db(row, column));
            }
        }
    }
    assert_eq!(best.0, profile_peak);
    assert!((map.range_m(best.0) - 3.0).abs() < 0.03);
    assert!((map.angle_rad(best.1).to_degrees() + 20.0).abs() < 2.5);
    assert_eq!(map.as_slice().len(), map.range_bins() * map.angle_bins());
}

#[test]
fn every_window_and_cfar_kind_finds_the_scatterer() {
    use dimrad_dsp::cfar::{CfarConfig, CfarKind};
    use dimrad_dsp::window::WindowKind;
    let radar = table_i();
    let cube = synthesize(
        &radar,
        &[Scatterer::at(2.2, -17.0)],
        noise_rms_for(1000.0, 20.0),
        51,
    );
    for range_window in [
        WindowKind::Rectangular,
        WindowKind::Hann,
        WindowKind::Blackman,
    ] {
        for kind in [CfarKind::CellAveraging, CfarKind::OrderedStatistic] {
            let config = DspConfig {
                range_window,
                range_cfar: CfarConfig {
                    kind,
                    ..CfarConfig::default()
                },
                range_fft_size: 512,
                angle_fft_size: 128,
                ..DspConfig::default()
            };
            let mut chain = DspChain::new(&radar, &config).unwrap();
            let strongest = chain.process(cube.view(), None).as_slice()[0];
            assert!(
                (strongest.range_m - 2.2).abs() < 0.01
                    && (strongest.angle_rad.to_degrees() + 17.0).abs() < 1.5,
                "{range_window:?} {kind:?}: {strongest:?}"
            );
        }
    }
}

#[test]
fn without_a_window_scatterers_1_5_range_resolutions_apart_are_both_found() {
    use dimrad_dsp::window::WindowKind;
    let radar = table_i();
    let separation_m = 1.5 * range_resolution_m();
    let scene = [
        Scatterer::at(3.0, 0.0),
        Scatterer::at(3.0 + separation_m, 0.0),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 20.0), 52);
    let config = DspConfig {
        range_window: WindowKind::Rectangular,
        ..DspConfig::default()
    };
    let mut chain = DspChain::new(&radar, &config).unwrap();
    let targets = chain.process(cube.view(), None).as_slice().to_vec();
    for scatterer in scene {
        let found = targets
            .iter()
            .any(|t| (f64::from(t.range_m) - scatterer.range_m).abs() < range_resolution_m() / 2.0);
        assert!(found, "{scatterer:?} not in {targets:?}");
    }
}
