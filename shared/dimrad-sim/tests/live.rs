//! The live simulation: its IMU stream does not depend on the radar frames
//! drawn, approach 0 is exactly the plain simulation, and a looping live
//! simulation continues on one clock with the next seed.

use dimrad_sim::live::{LiveSimSettings, LiveSimulation};
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};

const SEED: u64 = 11;

fn params(frames: u32) -> SimParams {
    let mut params = SimParams::default();
    params.walker.frames = Some(frames);
    params
}

#[test]
fn the_imu_stream_is_the_same_whether_frames_are_drawn_or_not() {
    let mut imu_only = Simulation::new(DEFAULT_CFG, "cfg", &params(3), SEED).unwrap();
    let mut both = Simulation::new(DEFAULT_CFG, "cfg", &params(3), SEED).unwrap();
    let mut cube = both.new_cube();
    let alone: Vec<_> = (0..60).map(|_| imu_only.next_imu_sample()).collect();
    let mut interleaved = Vec::new();
    while let Some(frame) = both.next_frame(&mut cube) {
        while both.next_imu_t_s() < frame.t_s + both.frame_period_s() - 1e-9 {
            interleaved.push(both.next_imu_sample());
        }
    }
    assert_eq!(interleaved.len(), 60);
    assert_eq!(alone, interleaved);
}

#[test]
fn frames_into_a_slice_equal_the_cube_frames_and_restart_repeats_them() {
    let mut sim = Simulation::new(DEFAULT_CFG, "cfg", &params(2), SEED).unwrap();
    let mut reference = Simulation::new(DEFAULT_CFG, "cfg", &params(2), SEED).unwrap();
    let mut cube = reference.new_cube();
    let mut slice = sim.new_cube();
    let mut first = Vec::new();
    while let Some(truth) = reference.next_frame(&mut cube) {
        let frame = sim.next_frame_into(slice.as_mut_slice()).unwrap();
        assert_eq!((frame.frame, frame.t_s), (truth.frame, truth.t_s));
        assert_eq!(slice, cube);
        first.push(cube.clone());
    }
    assert!(sim.next_frame_into(slice.as_mut_slice()).is_none());
    sim.restart_frames(SEED);
    for expected in &first {
        sim.next_frame_into(slice.as_mut_slice()).unwrap();
        assert_eq!(&slice, expected);
    }
}

#[test]
fn a_looping_live_simulation_runs_the_next_approach_on_the_same_clock() {
    let settings = LiveSimSettings {
        seed: SEED,
        frames: 2,
        ..LiveSimSettings::default()
    };
    let params = settings.apply(SimParams::default());
    let mut live = LiveSimulation::new(DEFAULT_CFG, "cfg", &params, &settings).unwrap();
    let mut next = Simulation::new(DEFAULT_CFG, "cfg", &params, SEED).unwrap();
    next.restart_frames(SEED + 1);
    next.restart_imu(SEED + 1);
    let mut slice = live.simulation().new_cube();
    let mut expected = next.new_cube();
    for index in 0..4u64 {
        let frame = live.next_frame_into(slice.as_mut_slice()).unwrap();
        assert_eq!(frame.index, index);
        assert!((frame.t_s - index as f64 * 0.1).abs() < 1e-12);
        if index >= 2 {
            next.next_frame_into(expected.as_mut_slice()).unwrap();
            assert_eq!(slice, expected, "frame {index}");
        }
    }
    // 0.2 s per approach at 200 Hz: 40 samples, then approach 1 from 0.2 s.
    let samples: Vec<_> = (0..50).map(|_| live.next_imu_sample().unwrap()).collect();
    assert!((samples[40].t_s - 0.2).abs() < 1e-12);
    let mut second = next.next_imu_sample();
    second.t_s += 0.2;
    assert_eq!(samples[40], second);

    let finite = LiveSimSettings {
        loop_approaches: false,
        ..settings
    };
    let mut once = LiveSimulation::new(DEFAULT_CFG, "cfg", &params, &finite).unwrap();
    assert_eq!((0..41).filter_map(|_| once.next_imu_sample()).count(), 40);
    assert!(once.next_frame_into(slice.as_mut_slice()).is_some());
    assert!(once.next_frame_into(slice.as_mut_slice()).is_some());
    assert!(once.next_frame_due().is_none());
}
