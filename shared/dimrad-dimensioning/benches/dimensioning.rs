//! Per-frame dimensioning: corner correction and pair search, the network,
//! the staircase fit and the tracker, on a 12-target frame of a staircase.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use dimrad_dimensioning::pipeline::{Dimensioner, DimensioningConfig, Mount};

fn per_frame(c: &mut Criterion) {
    let gamma_rad = (-24f32).to_radians();
    let targets = common::stair_targets(gamma_rad);
    let mount = Mount {
        height_cm: 44.0,
        tilt_rad: (-20f32).to_radians(),
    };
    let mut with_network = Dimensioner::new(
        DimensioningConfig::default(),
        mount,
        Some(common::some_network()),
    );
    let mut geometry_only = Dimensioner::new(DimensioningConfig::default(), mount, None);
    let mut group = c.benchmark_group("dimensioning_per_frame");
    group.bench_function("corners_network_staircase_tracker", |b| {
        b.iter(|| with_network.process(std::hint::black_box(&targets), gamma_rad, None))
    });
    group.bench_function("corners_staircase_tracker_only", |b| {
        b.iter(|| geometry_only.process(std::hint::black_box(&targets), gamma_rad, None))
    });
    group.finish();
}

criterion_group!(benches, per_frame);
criterion_main!(benches);
