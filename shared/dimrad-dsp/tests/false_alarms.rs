//! Noise-only cubes: the false-alarm count against the configured rate.
//!
//! The design rate ([`false_alarm_probability`]) assumes independent range
//! cells of 8 looks each. The range FFT zero pads 144 samples to 256 bins
//! and windows them, which correlates neighbouring cells (fewer independent
//! training cells, a heavier tail), while the chain tests only local maxima
//! (fewer tested cells). Measured on this profile the two nearly cancel at a
//! design rate of ~1e-2 (CA 286 vs 341 expected, OS 102 vs 92 in 24,600
//! cells); the stated tolerance is a factor of 3 either way.

mod common;

use common::{synthesize, table_i};
use dimrad_dsp::cfar::{false_alarm_probability, CfarConfig, CfarKind};
use dimrad_dsp::{DspChain, DspConfig};

/// Noise RMS per sample, counts: well above the i16 quantisation step.
const NOISE_RMS: f64 = 100.0;

/// Range CFAR hits and targets over `frames` noise-only frames, and the
/// range cells tested per frame.
fn false_alarms(config: &DspConfig, frames: u64) -> (usize, usize, usize) {
    let radar = table_i();
    let mut chain = DspChain::new(&radar, config).unwrap();
    let (mut hits, mut targets) = (0, 0);
    for seed in 0..frames {
        let cube = synthesize(&radar, &[], NOISE_RMS, 1000 + seed);
        targets += chain.process(cube.view(), None).len();
        hits += chain.range_detections();
    }
    // Bins 9..=254 at the default 0.2 m minimum range.
    (hits, targets, 246)
}

#[test]
fn at_a_measurable_design_rate_the_range_cfar_stays_within_a_factor_3_of_it() {
    for kind in [CfarKind::CellAveraging, CfarKind::OrderedStatistic] {
        let range_cfar = CfarConfig {
            kind,
            threshold_db: 3.0,
            ..CfarConfig::default()
        };
        let design = false_alarm_probability(&range_cfar, 16, 8);
        let frames = 40;
        let config = DspConfig {
            range_cfar,
            ..DspConfig::default()
        };
        let (hits, _, cells) = false_alarms(&config, frames);
        let expected = design * (cells as u64 * frames) as f64;
        assert!(
            expected > 30.0,
            "{kind:?}: expected count {expected} too small"
        );
        let hits = hits as f64;
        // docs/dsp.md quotes these (cargo test … -- --nocapture).
        println!("{kind:?}: {hits} false alarms, design {expected:.1}");
        assert!(
            hits <= 3.0 * expected && hits >= expected / 3.0,
            "{kind:?}: {hits} false alarms, design {expected:.1}"
        );
    }
}

#[test]
fn the_default_configuration_reports_no_target_in_noise() {
    let config = DspConfig::default();
    let design = false_alarm_probability(&config.range_cfar, 16, 8);
    // 4e-13 per cell: even 3× that over these frames expects no alarm.
    assert!(design < 1e-12, "{design}");
    let (hits, targets, _) = false_alarms(&config, 60);
    assert_eq!((hits, targets), (0, 0));
}
