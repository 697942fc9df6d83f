//! The per-frame dimensioning chain (corners, network, staircase fit,
//! tracker) and the IMU filter allocate nothing after construction.

mod common;

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_dimensioning::inclination::{
    ImuFilterConfig, ImuSample, InclinationFilter, InclinationHistory,
};
use dimrad_dimensioning::pipeline::{Dimensioner, DimensioningConfig, Mount};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn per_frame_dimensioning_allocates_nothing() {
    let gamma_rad = (-24f32).to_radians();
    let targets = common::stair_targets(gamma_rad);
    let mount = Mount {
        height_cm: 44.0,
        tilt_rad: (-20f32).to_radians(),
    };
    let mut dimensioner = Dimensioner::new(
        DimensioningConfig::default(),
        mount,
        Some(common::some_network()),
    );
    let mut estimates = 0;
    let allocations = allocations_during(|| {
        for _ in 0..200 {
            let estimate = dimensioner.process(&targets, gamma_rad, None);
            estimates += usize::from(
                estimate.enhanced.is_some()
                    && estimate.staircase.is_some()
                    && estimate.fused.is_some(),
            );
        }
    });
    assert_eq!(allocations, 0);
    // Every frame but the first: a track needs two fits.
    assert_eq!(estimates, 199);
}

#[test]
fn the_imu_filter_and_history_allocate_nothing() {
    let mut filter = InclinationFilter::new(ImuFilterConfig::default());
    let mut history = InclinationHistory::new(400, 0.05);
    let allocations = allocations_during(|| {
        for step in 0..2000 {
            let t_s = step as f64 * 0.005;
            let sample = ImuSample {
                t_s,
                accel_mps2: [-3.0, 0.0, 9.2],
                gyro_radps: [0.0, (t_s as f32).sin(), 0.0],
            };
            history.push(filter.update(&sample));
            if step % 20 == 19 {
                history.at(t_s - 0.012).unwrap();
            }
        }
    });
    assert_eq!(allocations, 0);
}
