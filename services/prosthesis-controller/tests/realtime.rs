//! The controller makes the real-time set-up of every DimRad process from
//! `[realtime]` and `[prosthesis_controller.realtime]`: without the
//! privilege, a SCHED_FIFO request is one warning line and it runs on; a
//! bad value stops it naming the section and key.

use std::time::Duration;

use dimrad_devices::harness::{unique_ipc, ServiceProcess};

const CONTROLLER: &str = env!("CARGO_BIN_EXE_dimrad-prosthesis-controller");

fn settings(dir: &tempfile::TempDir, text: &str) -> std::path::PathBuf {
    let path = dir.path().join("dimrad.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn an_unprivileged_controller_warns_once_and_runs_on() {
    let dir = tempfile::tempdir().unwrap();
    let config = settings(
        &dir,
        "[realtime]\nlock_memory = false\n\n[prosthesis_controller.realtime]\nfifo_priority = 75\ncpus = [0]\n",
    );
    let mut controller = ServiceProcess::start_unprivileged(
        CONTROLLER,
        &config,
        &unique_ipc("controller-rt"),
        &["--duration-s", "0.5"],
    );
    let finished = controller.wait_exit(Duration::from_secs(20));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let warnings: Vec<&str> = finished
        .stderr
        .lines()
        .filter(|line| line.contains("WARN"))
        .collect();
    assert_eq!(warnings.len(), 1, "{}", finished.stderr);
    assert!(
        warnings[0].ends_with(
            "dimrad-prosthesis-controller: SCHED_FIFO priority 75 not permitted (needs \
             CAP_SYS_NICE or an rtprio limit of at least 75; RLIMIT_RTPRIO is 0); running with \
             normal scheduling"
        ),
        "{}",
        warnings[0]
    );
    assert!(
        finished.stderr.contains(
            "dimrad-prosthesis-controller: real-time set-up: memory not locked, SCHED_OTHER, CPUs 0"
        ),
        "{}",
        finished.stderr
    );
    // It ran its loop to the end and printed its summary (no system was
    // running: no event).
    let summary: serde_json::Value = finished
        .stderr
        .lines()
        .rev()
        .find_map(|line| serde_json::from_str(line).ok())
        .unwrap_or_else(|| panic!("no summary line:\n{}", finished.stderr));
    assert_eq!(summary["events_received"], 0, "{summary}");
    assert_eq!(summary["final_mode"], "walking", "{summary}");
}

#[test]
fn a_bad_real_time_setting_stops_the_controller_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let config = settings(
        &dir,
        "[prosthesis_controller.realtime]\nfifo_priority = 120\n",
    );
    let mut controller = ServiceProcess::start_with_config(
        CONTROLLER,
        &config,
        &unique_ipc("controller-bad"),
        &["--duration-s", "0.5"],
    );
    let finished = controller.wait_exit(Duration::from_secs(20));
    assert_eq!(finished.code, Some(2), "{}", finished.stderr);
    assert!(
        finished
            .stderr
            .contains(":2: prosthesis_controller.realtime.fifo_priority = 120: expected 1 to 99"),
        "{}",
        finished.stderr
    );
}
