//! The `sim` source: the live simulator's cubes arrive bit-exact (equal to
//! a direct `Simulation` with the same seed, then the next approach with
//! the next seed), on the clock origin's time line, published when due.

mod common;

use std::time::Duration;

use common::{receive, shipped_cfg, subscribe, unique_ipc};
use dimrad_devices::harness::ServiceProcess;
use dimrad_ipc::payload::{as_complex, RadarCubeFrame, SourceKind};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_sim::live::LiveSimSettings;
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::Simulation;

const SEED: u64 = 5;
const FRAMES_PER_APPROACH: u32 = 3;
const FRAME_PERIOD_NS: u64 = 100_000_000;

#[test]
fn simulated_cubes_are_the_simulations_and_paced_at_the_frame_period() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("dimrad.toml");
    std::fs::write(
        &config,
        format!(
            "[sim]\nradar_cfg = {:?}\nseed = {SEED}\nframes = {FRAMES_PER_APPROACH}\n",
            shipped_cfg()
        ),
    )
    .unwrap();
    let settings = LiveSimSettings {
        seed: SEED,
        frames: FRAMES_PER_APPROACH,
        ..LiveSimSettings::default()
    };
    let cfg_text = std::fs::read_to_string(shipped_cfg()).unwrap();
    let params = settings.apply(SimParams::default());
    let mut expected = Simulation::new(&cfg_text, "cfg", &params, SEED).unwrap();
    let mut cube = expected.new_cube();

    let ipc = unique_ipc("sim");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    // Frame i is due at origin + i · 100 ms; the origin leaves the reader
    // time to start.
    let origin_ns = monotonic_ns() + 300_000_000;
    let reader = ServiceProcess::start_with_config(
        env!("CARGO_BIN_EXE_dimrad-radar-reader"),
        &config,
        &ipc,
        &[
            "--source",
            "sim",
            "--frames",
            "5",
            "--clock-origin-ns",
            &origin_ns.to_string(),
        ],
    );
    let mut next = 0u64;
    let received = receive(&mut subscriber, 5, Duration::from_secs(10), |frame| {
        assert_eq!(frame.header.source, SourceKind::Sim as u32);
        assert_eq!(frame.header.frame_index, next);
        assert_eq!(frame.header.t_ns, origin_ns + next * FRAME_PERIOD_NS);
        // Published when due, not before (and not long after).
        let due_ns = frame
            .header
            .trace
            .get_ns(Stage::AcquisitionComplete)
            .unwrap();
        assert!(due_ns >= frame.header.t_ns, "frame {next} early");
        assert!(
            due_ns - frame.header.t_ns < 30_000_000,
            "frame {next} {} ms late",
            (due_ns - frame.header.t_ns) / 1_000_000
        );
        assert!(frame.is_complete());
        // Approach 0 is the plain simulation; approach 1 the same stairs
        // with the next seed's noise.
        if next == u64::from(FRAMES_PER_APPROACH) {
            expected.restart_frames(SEED + 1);
        }
        expected.next_frame(&mut cube).unwrap();
        assert_eq!(frame.layout(), Some(cube.layout()));
        assert!(
            as_complex(frame.samples()) == cube.as_slice(),
            "frame {next} differs from the simulation"
        );
        next += 1;
    });
    assert_eq!(received, 5);
    assert!(monotonic_ns() >= origin_ns + 4 * FRAME_PERIOD_NS);
    let mut reader = reader;
    let finished = reader.wait_exit(Duration::from_secs(5));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    assert_eq!(summary["frames_published"], 5, "{summary}");
    assert_eq!(summary["steady_state_allocations"], 0, "{summary}");
}

#[test]
fn an_unpaced_simulation_without_loop_ends_after_one_approach_and_loses_no_frame() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("dimrad.toml");
    std::fs::write(
        &config,
        format!(
            "[sim]\nradar_cfg = {:?}\nseed = {SEED}\nframes = {FRAMES_PER_APPROACH}\nloop = false\n",
            shipped_cfg()
        ),
    )
    .unwrap();
    let ipc = unique_ipc("sim-once");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    let mut reader = ServiceProcess::start_with_config(
        env!("CARGO_BIN_EXE_dimrad-radar-reader"),
        &config,
        &ipc,
        &["--no-pace", "--clock-origin-ns", "0"],
    );
    let mut indices = Vec::new();
    let received = receive(&mut subscriber, 3, Duration::from_secs(10), |frame| {
        assert_eq!(frame.header.source, SourceKind::Sim as u32);
        assert_eq!(
            frame.header.t_ns,
            frame.header.frame_index * FRAME_PERIOD_NS
        );
        indices.push(frame.header.frame_index);
    });
    assert_eq!(received, 3);
    assert_eq!(indices, [0, 1, 2]);
    let finished = reader.wait_exit(Duration::from_secs(5));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert_eq!(finished.summary()["frames_published"], 3);
}
