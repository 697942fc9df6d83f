//! The running system, end to end: real processes started by `dimrad run`
//! on simulated staircase recordings.

use std::time::Duration;

use dimrad_client::StairEvents;
use dimrad_system_tests::{
    assert_nothing_left, dimrad, repo_path, sim_recording, summary, test_ipc, unique_prefix,
    SystemRun, OFFLINE_KEYS,
};

/// The shipped model, which both sides use.
fn model() -> String {
    repo_path("config/dimrad_model.json")
}

#[test]
fn live_events_equal_the_offline_replay_field_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let recording = sim_recording(dir.path(), 30, 7);
    let prefix = unique_prefix("e2e");
    let model_file = model();
    let mut run = SystemRun::start(
        &prefix,
        &[
            "--source",
            "replay",
            "--recording",
            &recording,
            "--json",
            "--model",
            &model_file,
        ],
    );
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    let live = run.events();
    let config = repo_path("config/dimrad.toml");
    let offline = dimrad(&[
        "replay",
        &recording,
        "--json",
        "--config",
        &config,
        "--model",
        &model_file,
    ]);
    assert_eq!(offline.code, 0, "{}", offline.stderr);
    let offline: Vec<_> = offline
        .json_lines()
        .into_iter()
        .filter(|line| line.get("summary").is_none())
        .collect();
    assert_eq!(
        live.len(),
        offline.len(),
        "one event per frame\n{}",
        run.log()
    );
    let mut with_estimate = 0;
    for (live, offline) in live.iter().zip(&offline) {
        for key in OFFLINE_KEYS {
            assert_eq!(
                live[key], offline[key],
                "frame {}: {key} differs: live {} offline {}",
                offline["frame"], live[key], offline[key]
            );
        }
        with_estimate += usize::from(!live["initial"].is_null());
    }
    assert!(
        with_estimate >= 3,
        "the staircase was seen in {with_estimate} frames"
    );
    let log = run.log();
    let worker = summary(&log, "frames_processed");
    assert_eq!(worker["frames_processed"], 30, "{worker}");
    assert_eq!(worker["steady_state_allocations"], 0, "{worker}");
    assert_eq!(worker["publish_errors"], 0, "{worker}");
    assert_nothing_left(&prefix);
}

#[test]
fn a_stuck_consumer_delays_neither_the_pipeline_nor_other_consumers() {
    let dir = tempfile::tempdir().unwrap();
    let recording = sim_recording(dir.path(), 30, 7);
    let prefix = unique_prefix("stuck");
    let settings = test_ipc(&prefix);
    // Subscribed before the run starts, never reading.
    let stuck = StairEvents::open(&settings, "stuck-consumer").unwrap();
    let active = StairEvents::open(&settings, "active-consumer").unwrap();
    let model = model();
    let mut run = SystemRun::start(
        &prefix,
        &[
            "--source",
            "replay",
            "--recording",
            &recording,
            "--json",
            "--model",
            &model,
        ],
    );
    let mut frames = Vec::new();
    let mut worst_end_to_end_ns = 0;
    while frames.len() < 30 {
        let Some(event) = active.receive_timeout(Duration::from_secs(20)).unwrap() else {
            panic!("events stopped after {frames:?}:\n{}", run.log());
        };
        let trace = event.header.trace;
        let end_to_end = trace
            .between_ns(
                dimrad_client::Stage::AcquisitionComplete,
                dimrad_client::Stage::ConsumerReceive,
            )
            .unwrap();
        worst_end_to_end_ns = worst_end_to_end_ns.max(end_to_end);
        frames.push(event.header.frame_index);
    }
    assert_eq!(frames, (0..30).collect::<Vec<u64>>());
    assert_eq!(active.events_lost(), 0);
    assert!(
        worst_end_to_end_ns < 1_000_000_000,
        "an event took {worst_end_to_end_ns} ns"
    );
    // The stuck consumer (read now, while the worker still runs) kept only
    // the newest events its buffer holds; nothing else happened to it.
    let mut kept = Vec::new();
    while let Some(event) = stuck.try_receive().unwrap() {
        kept.push(event.header.frame_index);
    }
    assert_eq!(kept, (14..30).collect::<Vec<u64>>());
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    assert_eq!(run.events().len(), 30, "the run's own display saw them all");
    let worker = summary(&run.log(), "frames_processed");
    assert_eq!(worker["publish_errors"], 0, "{worker}");
    drop((stuck, active));
    assert_nothing_left(&prefix);
}

#[test]
fn the_default_run_simulates_the_sensors_and_stops_cleanly_on_sigterm() {
    let prefix = unique_prefix("sim");
    let model = model();
    let mut run = SystemRun::start(&prefix, &["--json", "--model", &model]);
    let seen_stairs = run.wait_for(Duration::from_secs(30), |run| {
        run.events().iter().any(|event| event["status"] == "stairs")
    });
    assert!(seen_stairs, "{}", run.log());
    assert_eq!(run.terminate(), Some(0), "{}", run.log());
    let log = run.log();
    assert!(!log.contains("did not stop after SIGTERM"), "{log}");
    let frames: Vec<u64> = run
        .events()
        .iter()
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(frames, (0..frames.len() as u64).collect::<Vec<_>>());
    // Every process made its real-time set-up from the shipped settings
    // (memory locked, scheduling and CPUs as started) and said so.
    for binary in [
        "dimrad-radar-reader",
        "dimrad-imu-reader",
        "dimrad-dsp-worker",
        "dimrad-deadline-monitor",
    ] {
        let line = log
            .lines()
            .find(|line| line.contains(&format!("{binary}: real-time set-up: ")))
            .unwrap_or_else(|| panic!("no real-time set-up line of {binary}:\n{log}"));
        let refused = format!("{binary}: mlockall ");
        assert!(
            line.contains("memory locked, SCHED_OTHER, CPUs ") || log.contains(&refused),
            "{binary}: neither locked nor a warning:\n{log}"
        );
    }
    assert_nothing_left(&prefix);
}

#[test]
fn a_run_whose_worker_processed_no_frame_exits_non_zero() {
    // The simulated sensors' first frame is due 1.5 s after the start: a
    // run of 0.5 s ends before the worker has processed one.
    let prefix = unique_prefix("noframe");
    let mut run = SystemRun::start(&prefix, &["--json", "--model", "", "--duration-s", "0.5"]);
    let code = run.wait_exit(Duration::from_secs(30));
    let log = run.log();
    assert_eq!(code, Some(1), "{log}");
    assert!(
        log.contains("0 stair events")
            && log
                .contains("no stair event reached this display: the DSP worker processed no frame"),
        "{log}"
    );
    assert_nothing_left(&prefix);
}
