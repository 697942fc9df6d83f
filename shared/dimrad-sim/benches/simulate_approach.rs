//! A 5 s approach with the Table I profile: 50 radar frames and 1000 IMU
//! samples, simulated and encoded as `adc_data.bin`, `imu.csv` and
//! `truth.jsonl` into memory. Target: under 1 s.

use criterion::{criterion_group, criterion_main, Criterion};
use dimrad_sim::params::SimParams;
use dimrad_sim::recording::{stream_recording, RecordingSinks};
use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};

fn approach_params() -> SimParams {
    let mut params = SimParams::default();
    // 4 m to 0.5 m at 0.7 m/s: the paper's 5 s approach.
    params.walker.speed_mps = 0.7;
    params.person = Some(Default::default());
    params
}

fn simulate_approach(c: &mut Criterion) {
    let params = approach_params();
    let mut group = c.benchmark_group("simulate_approach");
    group.sample_size(10);
    group.bench_function("table1_50_frames_with_imu", |b| {
        b.iter(|| {
            let mut simulation = Simulation::new(DEFAULT_CFG, "default", &params, 1).unwrap();
            assert_eq!(simulation.frame_count(), 50);
            let mut adc = Vec::with_capacity(50 * 36_864);
            let mut imu = Vec::new();
            let mut truth = Vec::new();
            let summary = stream_recording(
                &mut simulation,
                RecordingSinks {
                    adc: &mut adc,
                    imu: &mut imu,
                    truth: &mut truth,
                },
            )
            .unwrap();
            assert_eq!(summary.imu_samples, 1000);
            summary
        })
    });
    group.finish();
}

criterion_group!(benches, simulate_approach);
criterion_main!(benches);
