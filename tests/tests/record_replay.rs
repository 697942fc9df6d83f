//! Recording the running system and replaying the recording through it:
//! `dimrad record` next to a live `dimrad run` on the simulated sensors,
//! then `dimrad run --source replay` (paced and unpaced) and `dimrad
//! replay` on the recording. Every event stream must equal the live one
//! field by field (latencies aside).

use std::path::Path;
use std::time::Duration;

use dimrad_ipc::payload::RadarCubeFrame;
use dimrad_ipc::Ipc;
use dimrad_recording::Recording;
use dimrad_system_tests::{
    assert_nothing_left, dimrad, repo_path, repo_root, summary, test_ipc, unique_prefix, SystemRun,
    OFFLINE_KEYS,
};
use serde_json::Value;

/// The shipped settings with a simulation of one approach of `frames`
/// frames (no loop), written to `dir`; returns the file's path.
fn sim_config(dir: &Path, frames: u32) -> String {
    let shipped = std::fs::read_to_string(repo_root().join("config/dimrad.toml")).unwrap();
    let text = shipped
        .replace("\nloop = true\n", "\nloop = false\n")
        .replace("\nframes = 0\n", &format!("\nframes = {frames}\n"));
    assert!(
        text.contains("\nloop = false\n") && text.contains(&format!("\nframes = {frames}\n")),
        "config/dimrad.toml's [sim] changed: update this test"
    );
    let path = dir.join("dimrad.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn model() -> String {
    repo_path("config/dimrad_model.json")
}

/// The JSON objects of a JSON Lines file.
fn json_lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|line| serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}")))
        .collect()
}

/// Fails with the first differing frame and field of `keys` (every key of
/// `expected`'s events but `latency` when `keys` is empty).
fn assert_same_events(what: &str, expected: &[Value], actual: &[Value], keys: &[&str]) {
    for (index, (e, a)) in expected.iter().zip(actual).enumerate() {
        let all: Vec<&str>;
        let keys = if keys.is_empty() {
            all = e
                .as_object()
                .expect("an event is an object")
                .keys()
                .map(String::as_str)
                .filter(|key| *key != "latency")
                .collect();
            &all[..]
        } else {
            keys
        };
        for key in keys {
            assert_eq!(
                e[key], a[key],
                "{what}: event {index} (frame {}): {key} differs: live {} here {}",
                e["frame"], e[key], a[key]
            );
        }
    }
    assert_eq!(
        expected.len(),
        actual.len(),
        "{what}: {} events live, {} here",
        expected.len(),
        actual.len()
    );
}

/// `dimrad run --source replay` of `recording`: its events and its log.
fn replay_through_the_system(config: &str, recording: &str, pace: bool) -> (Vec<Value>, String) {
    let prefix = unique_prefix("rec-replay");
    let model = model();
    let mut args = vec![
        "--source",
        "replay",
        "--recording",
        recording,
        "--json",
        "--model",
        &model,
    ];
    if !pace {
        args.push("--no-pace");
    }
    let mut run = SystemRun::spawn("run", config, &prefix, &args);
    assert_eq!(
        run.wait_exit(Duration::from_secs(120)),
        Some(0),
        "{}",
        run.log()
    );
    assert_nothing_left(&prefix);
    (run.events(), run.log())
}

/// The offline replay's frames (`dimrad replay --json`) and its summary.
fn offline_replay_with_summary(config: &str, recording: &str) -> (Vec<Value>, Value) {
    let offline = dimrad(&[
        "replay",
        recording,
        "--json",
        "--config",
        config,
        "--model",
        &model(),
    ]);
    assert_eq!(offline.code, 0, "{}", offline.stderr);
    let mut lines = offline.json_lines();
    let summary = lines.pop().expect("a summary line");
    assert!(summary.get("summary").is_some(), "{summary}");
    (lines, summary["summary"].clone())
}

/// The offline replay's frames (`dimrad replay --json`, summary dropped).
fn offline_replay(config: &str, recording: &str) -> Vec<Value> {
    offline_replay_with_summary(config, recording).0
}

/// Waits for the live run to end, then stops the recorder; the live events.
fn finish_live_and_recording(
    live: &mut SystemRun,
    recorder: &mut SystemRun,
    prefix: &str,
) -> Vec<Value> {
    assert_eq!(
        live.wait_exit(Duration::from_secs(120)),
        Some(0),
        "{}",
        live.log()
    );
    assert_eq!(recorder.terminate(), Some(0), "{}", recorder.log());
    assert_nothing_left(prefix);
    live.events()
}

/// Nothing was lost between the readers and the worker.
fn assert_nothing_dropped(log: &str) {
    let worker = summary(log, "frames_processed");
    assert_eq!(worker["radar_frames_lost"], 0, "{log}");
    assert_eq!(worker["imu_samples_lost"], 0, "{log}");
    assert_eq!(summary(log, "frames_seen")["frames_dropped"], 0, "{log}");
}

/// Starts `dimrad record --out DIR` on `prefix` and waits until it listens.
fn start_recorder(config: &str, prefix: &str, dir: &str, extra: &[&str]) -> SystemRun {
    let mut args = vec!["--out", dir];
    args.extend_from_slice(extra);
    let recorder = SystemRun::spawn("record", config, prefix, &args);
    let ipc = Ipc::open(&test_ipc(prefix), "record-test").unwrap();
    assert!(
        recorder.wait_for(Duration::from_secs(20), |_| {
            ipc.connections::<RadarCubeFrame>()
                .is_ok_and(|c| c.subscribers > 0)
        }),
        "the recorder never subscribed:\n{}",
        recorder.log()
    );
    recorder
}

#[test]
fn a_live_recording_replays_through_the_running_system_to_the_same_events() {
    let dir = tempfile::tempdir().unwrap();
    let config = sim_config(dir.path(), 30);
    let out = dir.path().join("stairs");
    let recording = out.display().to_string();
    let prefix = unique_prefix("rec-live");
    let mut recorder = start_recorder(
        &config,
        &prefix,
        &recording,
        &["--depth-cm", "30", "--height-cm", "16"],
    );
    let model = model();
    let mut live = SystemRun::spawn("run", &config, &prefix, &["--json", "--model", &model]);
    let live_events = finish_live_and_recording(&mut live, &mut recorder, &prefix);
    assert_eq!(live_events.len(), 30, "{}", live.log());
    assert_nothing_dropped(&live.log());

    let meta = Recording::open(&out).unwrap().meta;
    assert_eq!(
        meta.truth.map(|t| (t.depth_cm, t.height_cm)),
        Some((30.0, 16.0))
    );
    let recorder_summary = json_lines(&out.join("recorder.json")).remove(0);
    for key in [
        "frames_zero_filled",
        "frames_dropped_by_recorder",
        "imu_samples_dropped_by_recorder",
        "events_dropped_by_recorder",
        "steady_state_allocations",
    ] {
        assert_eq!(recorder_summary[key], 0, "{key}: {recorder_summary}");
    }
    assert_eq!(recorder_summary["frames_recorded"], 30);

    let recorded = json_lines(&out.join("events.jsonl"));
    assert_same_events("events.jsonl", &live_events, &recorded, &[]);
    let (paced, paced_log) = replay_through_the_system(&config, &recording, true);
    assert_same_events("paced replay", &live_events, &paced, &[]);
    assert_nothing_dropped(&paced_log);
    let (unpaced, unpaced_log) = replay_through_the_system(&config, &recording, false);
    assert_same_events("unpaced replay", &live_events, &unpaced, &[]);
    assert_nothing_dropped(&unpaced_log);
    let offline = offline_replay(&config, &recording);
    assert_same_events("dimrad replay", &live_events, &offline, &OFFLINE_KEYS);
    let with_estimate = live_events
        .iter()
        .filter(|e| !e["initial"].is_null())
        .count();
    assert!(
        with_estimate >= 3,
        "the staircase was seen in {with_estimate} frames"
    );
}

#[test]
fn a_recording_begun_in_the_middle_of_a_run_replays_to_the_live_events() {
    let dir = tempfile::tempdir().unwrap();
    let config = sim_config(dir.path(), 60);
    let out = dir.path().join("mid-run");
    let recording = out.display().to_string();
    let prefix = unique_prefix("rec-mid");
    let model = model();
    let mut live = SystemRun::spawn("run", &config, &prefix, &["--json", "--model", &model]);
    assert!(
        live.wait_for(Duration::from_secs(60), |run| run.events().len() >= 20),
        "{}",
        live.log()
    );
    let mut recorder = start_recorder(&config, &prefix, &recording, &[]);
    let live_events = finish_live_and_recording(&mut live, &mut recorder, &prefix);
    assert_eq!(live_events.len(), 60, "{}", live.log());
    let worker = summary(&live.log(), "frames_processed");
    assert!(worker["state_snapshots"].as_u64() >= Some(1), "{worker}");

    let recorder_summary = json_lines(&out.join("recorder.json")).remove(0);
    let first = recorder_summary["first_frame_index"]
        .as_u64()
        .unwrap_or_else(|| panic!("no first frame: {recorder_summary}"));
    assert!(first >= 20, "{recorder_summary}");
    assert_eq!(
        recorder_summary["frames_zero_filled"], 0,
        "{recorder_summary}"
    );
    assert!(out.join("worker_state.bin").is_file());
    let expected = &live_events[first as usize..];
    assert!(expected.len() >= 10, "{} frames recorded", expected.len());
    assert!(
        expected.iter().any(|e| !e["fused"].is_null()),
        "the recorded frames carry a tracked estimate"
    );

    let recorded = json_lines(&out.join("events.jsonl"));
    assert_same_events("events.jsonl", expected, &recorded, &[]);
    let (paced, paced_log) = replay_through_the_system(&config, &recording, true);
    assert_same_events("paced replay", expected, &paced, &[]);
    assert_nothing_dropped(&paced_log);
    let (unpaced, _) = replay_through_the_system(&config, &recording, false);
    assert_same_events("unpaced replay", expected, &unpaced, &[]);
    let (offline, replayed) = offline_replay_with_summary(&config, &recording);
    assert_eq!(replayed["worker_state_restored"], true, "{replayed}");
    assert_same_events("dimrad replay", expected, &offline, &OFFLINE_KEYS);
}

#[test]
fn an_unpaced_replay_of_a_long_recording_drops_and_retimes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("long").display().to_string();
    let sim = dimrad(&[
        "sim",
        "recording",
        "--out",
        &recording,
        "--frames",
        "100",
        "--seed",
        "3",
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let config = repo_path("config/dimrad.toml");
    let (events, log) = replay_through_the_system(&config, &recording, false);
    assert_nothing_dropped(&log);
    assert_eq!(summary(&log, "frames_published")["backpressure_stalls"], 0);
    assert_eq!(summary(&log, "samples_published")["backpressure_stalls"], 0);
    let offline = offline_replay(&config, &recording);
    assert_eq!(offline.len(), 100);
    assert_same_events("unpaced replay", &offline, &events, &OFFLINE_KEYS);
}

#[test]
fn a_recording_cut_by_kill_9_replays_up_to_its_last_complete_frame() {
    let dir = tempfile::tempdir().unwrap();
    let config = sim_config(dir.path(), 60);
    let out = dir.path().join("cut");
    let recording = out.display().to_string();
    let prefix = unique_prefix("rec-kill");
    let mut recorder = start_recorder(&config, &prefix, &recording, &[]);
    let model = model();
    let live = SystemRun::spawn("run", &config, &prefix, &["--json", "--model", &model]);
    assert!(
        live.wait_for(Duration::from_secs(60), |run| run.events().len() >= 12),
        "{}",
        live.log()
    );
    // SAFETY: kill(2) on the recorder, a child of this test.
    assert_eq!(
        unsafe { libc::kill(recorder.pid() as libc::pid_t, libc::SIGKILL) },
        0
    );
    let _ = recorder.wait_exit(Duration::from_secs(10));
    drop(live);
    assert_nothing_left(&prefix);

    let cfg_path = out.join("radar.cfg");
    let cfg_text = std::fs::read_to_string(&cfg_path).unwrap();
    let frame_bytes = dimrad_core::radar_config::RadarConfig::parse(&cfg_text, "radar.cfg")
        .unwrap()
        .raw_frame_layout()
        .unwrap()
        .frame_bytes();
    let adc_bytes = std::fs::metadata(out.join("adc_data.bin")).unwrap().len() as usize;
    let complete = adc_bytes / frame_bytes;
    assert!(complete >= 8, "{complete} frames recorded before the kill");
    let offline = offline_replay(&config, &recording);
    assert_eq!(offline.len(), complete, "every complete frame replays");
    let with_gamma = offline.iter().filter(|f| !f["gamma_deg"].is_null()).count();
    assert!(
        with_gamma + 2 >= complete,
        "{with_gamma} of {complete} frames have γ"
    );

    let label = dimrad(&[
        "record",
        "--label",
        &recording,
        "--depth-cm",
        "28.5",
        "--height-cm",
        "17",
    ]);
    assert_eq!(label.code, 0, "{}", label.stderr);
    let truth = Recording::open(&out).unwrap().meta.truth.unwrap();
    assert_eq!((truth.depth_cm, truth.height_cm), (28.5, 17.0));
}
