//! The real-time set-up at start-up (`dimrad_runtime::realtime`, the same call
//! in every service), seen from outside the process: what the system
//! refuses is exactly one warning line and the reader still publishes its
//! frames; what it permits is in force (read from `/proc/PID`); the start-up
//! line reports it. No test needs root: the refusals are made certain by
//! starting the reader without CAP_SYS_NICE and CAP_IPC_LOCK.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{receive, shipped_cfg, subscribe, unique_ipc};
use dimrad_devices::harness::{Finished, ServiceProcess, CAP_SYS_NICE};
use dimrad_ipc::payload::RadarCubeFrame;

const READER: &str = env!("CARGO_BIN_EXE_dimrad-radar-reader");
const FRAMES: u64 = 12;

/// A settings file with the simulator's profile and `realtime` (TOML for
/// `[realtime]` and `[radar_reader.realtime]`).
fn config(dir: &Path, realtime: &str) -> PathBuf {
    let path = dir.join("dimrad.toml");
    std::fs::write(
        &path,
        format!("[sim]\nradar_cfg = {:?}\n\n{realtime}", shipped_cfg()),
    )
    .unwrap();
    path
}

/// What the running reader's `/proc/PID` says.
#[derive(Debug)]
struct ProcState {
    cpus_allowed_list: String,
    locked_kib: u64,
    effective_caps: u64,
    policy: u32,
    rt_priority: u32,
}

fn proc_state(pid: u32) -> ProcState {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|line| line.strip_prefix(name))
            .unwrap_or_else(|| panic!("no {name} in /proc/{pid}/status"))
            .trim()
            .to_owned()
    };
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // After "pid (comm)" the fields start at number 3 (state); rt_priority
    // is field 40, policy field 41 (proc(5)).
    let fields: Vec<&str> = stat[stat.rfind(')').unwrap() + 1..]
        .split_whitespace()
        .collect();
    ProcState {
        cpus_allowed_list: field("Cpus_allowed_list:"),
        locked_kib: field("VmLck:")
            .trim_end_matches("kB")
            .trim()
            .parse()
            .unwrap(),
        effective_caps: u64::from_str_radix(&field("CapEff:"), 16).unwrap(),
        rt_priority: fields[40 - 3].parse().unwrap(),
        policy: fields[41 - 3].parse().unwrap(),
    }
}

/// Starts the reader (`start` picks privileged or not), waits for its first
/// frames, reads its `/proc` state while it runs, and returns it with the
/// finished run once all frames arrived.
fn run_reader(
    realtime: &str,
    start: fn(&str, &Path, &dimrad_ipc::IpcSettings, &[&str]) -> ServiceProcess,
) -> (ProcState, Finished, usize) {
    let dir = tempfile::tempdir().unwrap();
    let config = config(dir.path(), realtime);
    let ipc = unique_ipc("realtime");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    let frames = FRAMES.to_string();
    let mut reader = start(
        READER,
        &config,
        &ipc,
        &["--source", "sim", "--sim-speed", "4", "--frames", &frames],
    );
    let first = receive(&mut subscriber, 1, Duration::from_secs(20), |_| {});
    assert!(first >= 1, "no frame from the reader");
    let state = proc_state(reader.pid());
    let rest = receive(
        &mut subscriber,
        FRAMES as usize - first,
        Duration::from_secs(20),
        |_| {},
    );
    let finished = reader.wait_exit(Duration::from_secs(20));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    (state, finished, first + rest)
}

fn warnings(finished: &Finished) -> Vec<&str> {
    finished
        .stderr
        .lines()
        .filter(|line| line.contains("WARN"))
        .collect()
}

fn start_up_line(finished: &Finished) -> &str {
    finished
        .stderr
        .lines()
        .find(|line| line.contains("dimrad-radar-reader: real-time set-up: "))
        .unwrap_or_else(|| panic!("no start-up line:\n{}", finished.stderr))
}

#[test]
fn an_unprivileged_sched_fifo_request_is_one_warning_and_frames_still_flow() {
    let (state, finished, received) = run_reader(
        "[realtime]\nlock_memory = false\n\n[radar_reader.realtime]\nfifo_priority = 80\n",
        ServiceProcess::start_unprivileged,
    );
    assert_eq!(
        state.effective_caps & (1 << CAP_SYS_NICE),
        0,
        "the test set-up failed: the reader has CAP_SYS_NICE"
    );
    assert_eq!(state.policy, 0, "SCHED_OTHER expected: {state:?}");
    let warnings = warnings(&finished);
    assert_eq!(warnings.len(), 1, "{}", finished.stderr);
    assert!(
        warnings[0].ends_with(
            "dimrad-radar-reader: SCHED_FIFO priority 80 not permitted (needs CAP_SYS_NICE or an \
             rtprio limit of at least 80; RLIMIT_RTPRIO is 0); running with normal scheduling"
        ),
        "{}",
        warnings[0]
    );
    assert!(start_up_line(&finished).contains("memory not locked, SCHED_OTHER, CPUs "));
    assert_eq!(received, FRAMES as usize);
    assert_eq!(finished.summary()["frames_published"], FRAMES);
}

#[test]
fn the_affinity_to_cpu_0_is_in_force_and_reported() {
    let (state, finished, received) = run_reader(
        "[realtime]\nlock_memory = false\ncpus = [0]\n\n[radar_reader.realtime]\nfifo_priority = 0\n",
        ServiceProcess::start_with_config,
    );
    assert_eq!(state.cpus_allowed_list, "0");
    assert!(warnings(&finished).is_empty(), "{}", finished.stderr);
    assert!(
        start_up_line(&finished).ends_with("memory not locked, SCHED_OTHER, CPUs 0"),
        "{}",
        finished.stderr
    );
    assert_eq!(received, FRAMES as usize);
}

#[test]
fn a_cpu_that_is_not_present_is_one_warning_and_the_reader_runs_on() {
    let (state, finished, received) = run_reader(
        "[realtime]\nlock_memory = false\n\n[radar_reader.realtime]\nfifo_priority = 0\ncpus = [1023]\n",
        ServiceProcess::start_with_config,
    );
    let warnings = warnings(&finished);
    assert_eq!(warnings.len(), 1, "{}", finished.stderr);
    assert!(
        warnings[0].ends_with(&format!(
            "dimrad-radar-reader: CPU affinity 1023 not applied: no CPU of 1023 is present or \
             allowed; running on CPUs {}",
            state.cpus_allowed_list
        )),
        "{}",
        warnings[0]
    );
    assert_eq!(received, FRAMES as usize);
}

#[test]
fn memory_is_locked_or_one_warning_says_why() {
    let (state, finished, received) = run_reader(
        "[radar_reader.realtime]\nfifo_priority = 0\n",
        ServiceProcess::start_with_config,
    );
    let warnings = warnings(&finished);
    let line = start_up_line(&finished);
    if line.contains("memory locked") {
        assert!(warnings.is_empty(), "{}", finished.stderr);
        assert!(state.locked_kib > 0, "{state:?}");
    } else {
        assert!(line.contains("memory not locked"), "{line}");
        assert_eq!(warnings.len(), 1, "{}", finished.stderr);
        assert!(
            warnings[0].contains("dimrad-radar-reader: mlockall ")
                && warnings[0].ends_with("; memory not locked"),
            "{}",
            warnings[0]
        );
        assert_eq!(state.locked_kib, 0);
    }
    assert_eq!(received, FRAMES as usize);
}

#[test]
fn without_cap_ipc_lock_a_finite_memlock_limit_is_one_warning() {
    let (state, finished, received) = run_reader(
        "[radar_reader.realtime]\nfifo_priority = 0\n",
        ServiceProcess::start_unprivileged,
    );
    let warnings = warnings(&finished);
    assert_eq!(warnings.len(), 1, "{}", finished.stderr);
    assert!(
        warnings[0].ends_with(
            "dimrad-radar-reader: mlockall not applied: RLIMIT_MEMLOCK is 64 KiB, not unlimited, \
             and the process lacks CAP_IPC_LOCK (needs LimitMEMLOCK=infinity or `ulimit -l \
             unlimited`); memory not locked"
        ),
        "{}",
        warnings[0]
    );
    assert_eq!(state.locked_kib, 0);
    assert_eq!(received, FRAMES as usize);
}

/// Whether this test process could make a thread SCHED_FIFO (root, or
/// CAP_SYS_NICE, or an rtprio limit).
fn may_use_fifo() -> bool {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let caps = status
        .lines()
        .find_map(|line| line.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .unwrap_or(0);
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: one valid rlimit for the kernel to fill.
    unsafe { libc::getrlimit(libc::RLIMIT_RTPRIO, &mut limit) };
    caps & (1 << CAP_SYS_NICE) != 0 || limit.rlim_cur >= 1
}

#[test]
fn a_permitted_sched_fifo_request_is_in_force() {
    if !may_use_fifo() {
        eprintln!("skipped: this test runs without CAP_SYS_NICE and without an rtprio limit");
        return;
    }
    // Priority 1, the lowest: harmless to whatever else runs here.
    let (state, finished, received) = run_reader(
        "[realtime]\nlock_memory = false\n\n[radar_reader.realtime]\nfifo_priority = 1\n",
        ServiceProcess::start_with_config,
    );
    assert_eq!((state.policy, state.rt_priority), (1, 1), "{state:?}");
    assert!(warnings(&finished).is_empty(), "{}", finished.stderr);
    assert!(
        start_up_line(&finished).contains("memory not locked, SCHED_FIFO priority 1, CPUs "),
        "{}",
        finished.stderr
    );
    assert_eq!(received, FRAMES as usize);
}
