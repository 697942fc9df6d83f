//! Per-frame time of the DSP chain on a Table I cube (144 samples, 8 loops,
//! 2 TX, 4 RX) with five stair-like scatterers: the fast zero-Doppler path
//! (`process`) and the full 3D-FFT path (`process_full`: range FFT of every
//! chirp, Doppler FFT over the loops, angle FFT at every range and Doppler
//! bin), side by side in one group.
//!
//! Group `worker_input`: what the DSP worker saves by running the chain on
//! the cube where it lies (a `RawCubeView` of the frame in shared memory;
//! here a plain buffer stands in for the shared-memory sample) instead of
//! first copying it into a `RawCube`, as it did before: the copy of one
//! Table I frame (9216 samples, 36 KiB) alone, and the fast path with and
//! without it.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use common::{noise_rms_for, synthesize, table_i, Scatterer};
use criterion::{criterion_group, criterion_main, Criterion};
use dimrad_core::dca1000::{RawCube, RawCubeView};
use dimrad_dsp::{DspChain, DspConfig};

fn dsp_chain(c: &mut Criterion) {
    let radar = table_i();
    // Corners of a staircase seen from below and in front, one moving target.
    let scene = [
        Scatterer::at(1.20, -22.0),
        Scatterer::at(1.38, -12.0),
        Scatterer::at(1.61, -3.0),
        Scatterer::at(1.85, 5.0),
        Scatterer::at(2.60, 15.0).moving(1.2),
    ];
    let cube = synthesize(&radar, &scene, noise_rms_for(1000.0, 15.0), 1);
    let config = DspConfig {
        diagnostics: true,
        ..DspConfig::default()
    };
    let mut chain = DspChain::new(&radar, &config).unwrap();
    let found = chain.process(cube.view(), None).len();
    assert!(found >= 3, "only {found} targets in the bench scene");

    let mut group = c.benchmark_group("dsp_chain");
    group.bench_function("fast_zero_doppler", |b| {
        b.iter(|| black_box(chain.process(black_box(cube.view()), None).len()))
    });
    group.bench_function("fast_zero_doppler_host_velocity", |b| {
        b.iter(|| black_box(chain.process(black_box(cube.view()), Some(-0.6)).len()))
    });
    group.bench_function("full_3d_fft", |b| {
        b.iter(|| {
            black_box(
                chain
                    .process_full(black_box(cube.view()), None)
                    .map(|t| t.len()),
            )
        })
    });
    group.finish();
}

fn worker_input(c: &mut Criterion) {
    let radar = table_i();
    let scene = [Scatterer::at(1.20, -22.0), Scatterer::at(1.61, -3.0)];
    let frame = synthesize(&radar, &scene, noise_rms_for(1000.0, 15.0), 2);
    let layout = frame.layout();
    // The published frame, in memory the worker does not own.
    let published = frame.as_slice().to_vec();
    let mut copy = RawCube::new(layout);
    let mut chain = DspChain::new(&radar, &DspConfig::default()).unwrap();

    let mut group = c.benchmark_group("worker_input");
    group.bench_function("copy_36_kib_into_cube", |b| {
        b.iter(|| {
            copy.as_mut_slice()
                .copy_from_slice(black_box(published.as_slice()));
            black_box(copy.as_slice().as_ptr());
        })
    });
    group.bench_function("copy_then_fast_zero_doppler", |b| {
        b.iter(|| {
            copy.as_mut_slice()
                .copy_from_slice(black_box(published.as_slice()));
            black_box(chain.process(copy.view(), None).len())
        })
    });
    group.bench_function("in_place_fast_zero_doppler", |b| {
        b.iter(|| {
            let cube = RawCubeView::new(layout, black_box(published.as_slice())).unwrap();
            black_box(chain.process(cube, None).len())
        })
    });
    group.finish();
}

criterion_group!(benches, dsp_chain, worker_input);
criterion_main!(benches);
