//! `DspChain::process` and `process_full` allocate nothing after start-up,
//! with and without the diagnostic outputs' buffers.

mod common;

use alloc_counter::{allocations_during, CountingAllocator};
use common::{noise_rms_for, synthesize, table_i, Scatterer};
use dimrad_core::dca1000::RawCube;
use dimrad_dsp::{DspChain, DspConfig};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn scene_cube() -> (dimrad_core::radar_config::RadarConfig, RawCube) {
    let radar = table_i();
    let scene = [
        Scatterer::at(1.0, -15.0),
        Scatterer::at(1.3, 10.0),
        Scatterer::at(2.2, 0.0).moving(0.5),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 15.0), 5);
    (radar, cube)
}

#[test]
fn processing_a_frame_with_diagnostics_allocates_nothing() {
    let (radar, cube) = scene_cube();
    let config = DspConfig {
        diagnostics: true,
        ..DspConfig::default()
    };
    let mut chain = DspChain::new(&radar, &config).unwrap();
    // Warm-up: the first call may let rustfft or the OS settle lazily.
    chain.process(cube.view(), None);
    chain.process_full(cube.view(), None).unwrap();
    let mut found = 0;
    let allocations = allocations_during(|| {
        for velocity in [None, Some(0.5), Some(-1.0)] {
            found += chain.process(cube.view(), velocity).len();
            found += chain.process_full(cube.view(), velocity).unwrap().len();
            found += chain.range_angle_map().unwrap().range_bins();
        }
    });
    assert_eq!(allocations, 0);
    assert!(found > 0);
}

#[test]
fn processing_a_frame_without_diagnostics_allocates_nothing() {
    let (radar, cube) = scene_cube();
    let mut chain = DspChain::new(&radar, &DspConfig::default()).unwrap();
    assert!(!chain.has_diagnostics());
    chain.process(cube.view(), None);
    let mut found = 0;
    let allocations = allocations_during(|| {
        for velocity in [None, Some(0.5), Some(-1.0)] {
            found += chain.process(cube.view(), velocity).len();
            // Asking for a diagnostic output it has no buffers for is an
            // error, not an allocation.
            found += usize::from(chain.range_angle_map().is_err());
        }
    });
    assert_eq!(allocations, 0);
    assert!(found > 3);
}
