//! `DspChain::process` and `process_full` allocate nothing after start-up.

mod common;

use alloc_counter::{allocations_during, CountingAllocator};
use common::{noise_rms_for, synthesize, table_i, Scatterer};
use dimrad_dsp::{DspChain, DspConfig};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn processing_a_frame_allocates_nothing() {
    let radar = table_i();
    let scene = [
        Scatterer::at(1.0, -15.0),
        Scatterer::at(1.3, 10.0),
        Scatterer::at(2.2, 0.0).moving(0.5),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 15.0), 5);
    let mut chain = DspChain::new(&radar, &DspConfig::default()).unwrap();
    // Warm-up: the first call may let rustfft or the OS settle lazily.
    chain.process(cube.view(), None);
    chain.process_full(cube.view(), None);
    let mut found = 0;
    let allocations = allocations_during(|| {
        for velocity in [None, Some(0.5), Some(-1.0)] {
            found += chain.process(cube.view(), velocity).len();
            found += chain.process_full(cube.view(), velocity).len();
            found += chain.range_angle_map().range_bins();
        }
    });
    assert_eq!(allocations, 0);
    assert!(found > 0);
}
