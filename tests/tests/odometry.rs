//! The IMU's dead-reckoned advance against the simulated walker: the
//! product's inclination filter and odometer on the simulator's noisy IMU.

use dimrad_dimensioning::inclination::{AnklePivot, ImuFilterConfig, InclinationFilter};
use dimrad_sim::gait::{Gait, Trajectory};
use dimrad_sim::imu::ImuSimulator;
use dimrad_sim::params::{ImuParams, WalkerParams};
use rand::SeedableRng;

#[test]
fn the_dead_reckoned_advance_follows_the_walker_over_every_stride() {
    for (seed, walker) in [
        (1, WalkerParams::default()),
        (
            2,
            WalkerParams {
                speed_mps: 1.3,
                cadence_steps_per_min: 120.0,
                initial_phase: 0.7,
                start_distance_m: 6.0,
                ..WalkerParams::default()
            },
        ),
    ] {
        let gait = Gait::new(&walker).unwrap();
        let mut imu = ImuSimulator::new(
            &ImuParams::default(),
            rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        );
        let mut filter =
            InclinationFilter::new(ImuFilterConfig::default()).with_ankle_pivot(AnklePivot {
                sensor_height_m: walker.mount_height_m as f32,
                tilt_rad: (walker.mount_tilt_deg as f32).to_radians(),
            });
        // (advance, true position) at every sample with an advance.
        let mut track = Vec::new();
        while imu.next_t_s() < gait.approach_duration_s() {
            let sample = imu.next_sample(&gait);
            let estimate = filter.update(&sample.to_sample());
            if let Some(odometry) = estimate.odometry {
                assert_eq!(odometry.epoch, 0, "the filter never restarts here");
                track.push((odometry.advance_m, gait.pose(sample.t_s).position_m[0]));
            }
        }
        assert!(
            track.len() as f64 > 0.8 * gait.approach_duration_s() * 200.0,
            "the advance starts within the first stance"
        );
        // Over every stretch of one stride (a cycle, 200 Hz), the advance
        // is within 5 cm of the walker's: a tread is 22–37 cm deep.
        let cycle = (gait.cycle_period_s() * 200.0) as usize;
        let worst_m = track
            .windows(cycle)
            .map(|w| {
                let (first, last) = (w[0], w[cycle - 1]);
                ((last.0 - first.0) - (last.1 - first.1)).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst_m < 0.05, "seed {seed}: {worst_m} m off over a stride");
        let stride_m = gait.stride_length_m();
        assert!(
            stride_m > 0.9,
            "a stride is long enough to matter: {stride_m}"
        );
    }
}
