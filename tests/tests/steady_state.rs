//! The steady state of every service, proved on a long run: the
//! radar reader, the IMU reader, the DSP worker, the deadline monitor and
//! a consumer (the example prosthesis controller) run 10,000 radar frames
//! of the simulator over shared memory (and 3,000 over the copying
//! Unix-socket transport), paced many times faster than real (flat out:
//! the radar at 10 Hz would take 1000 s), and
//!
//! - none of them allocates on the heap after its warm-up: each counts
//!   its own allocations with the counting allocator and prints them in
//!   its exit summary; iceoryx2 0.10's own allocations (one per loan, the
//!   WaitSet's per wake-up) are counted apart and only reported;
//! - none of them grows in memory: VmRSS and VmHWM of each process, read
//!   from /proc at about frame 1000 and again at the last frame, may grow
//!   by at most [`RSS_TOLERANCE_KIB`].

use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use dimrad_client::StairEvents;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{ImuSample, RadarCubeFrame};
use dimrad_ipc::trace::monotonic_ns;
use dimrad_ipc::{Ipc, Transport};
use dimrad_system_tests::{
    assert_nothing_left, repo_path, repo_root, test_ipc, unique_prefix, workspace_binary,
};

/// Pacing speed of both simulated sensors: 10 Hz × 32 = 320 frames/s
/// (and 6400 IMU samples/s), about 31 s for the run; slower than the
/// fastest the debug build sustains on 2 cores, so that the run measures
/// the steady state, not an overload.
const SIM_SPEED: &str = "32";
/// The early memory sample is taken at this frame: the warm-up (first
/// loans of every shared-memory sample, first reports, first decisions)
/// is long over.
const EARLY_FRAME: u64 = 1_000;
/// How much VmRSS and VmHWM may grow from the early to the late sample,
/// KiB: 64 pages. Memory allocated at start-up is touched page by page
/// the first time it is used, and RSS counts a page only then: the
/// latency histograms' buckets for latencies not seen before frame 1000,
/// the deeper stack of a rare path, a shared-memory sample not yet cycled
/// (up to 20 pages seen on this VM). That is first touch of reserved
/// memory, not growth (heap growth is what the allocation counts rule
/// out); a leak of one allocation per frame (≥ 32 B with malloc's chunk
/// header, ≥ 280 KiB over the 9,000 frames of the shared-memory run) would
/// still exceed it.
const RSS_TOLERANCE_KIB: u64 = 256;
/// Longest the whole run may take before the test gives up.
const RUN_TIMEOUT: Duration = Duration::from_secs(150);

/// A started service and its collected output.
struct Service {
    name: &'static str,
    child: Child,
    stdout: Option<JoinHandle<String>>,
    stderr: Option<JoinHandle<String>>,
}

fn read_all(mut stream: impl Read + Send + 'static) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stream.read_to_string(&mut text);
        text
    })
}

impl Service {
    fn start(name: &'static str, binary: &str, args: &[String]) -> Self {
        let mut child = Command::new(workspace_binary(binary))
            .current_dir(repo_root())
            .args(args)
            .env("RUST_LOG", "info")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {binary}: {e}"));
        let stdout = Some(read_all(child.stdout.take().expect("stdout")));
        let stderr = Some(read_all(child.stderr.take().expect("stderr")));
        Self {
            name,
            child,
            stdout,
            stderr,
        }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGTERM (unless it already ended), then its exit code, stdout and stderr.
    fn stop(mut self) -> (Option<i32>, String, String) {
        if self.child.try_wait().expect("waitpid").is_none() {
            // SAFETY: kill(2) on our own, not yet reaped child.
            unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGTERM) };
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("waitpid") {
                break status;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                break self.child.wait().expect("waitpid");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let join = |handle: Option<JoinHandle<String>>| {
            handle
                .map(|h| h.join().unwrap_or_default())
                .unwrap_or_default()
        };
        (
            status.code(),
            join(self.stdout.take()),
            join(self.stderr.take()),
        )
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// VmRSS and VmHWM of `pid`, KiB.
fn memory_kib(pid: u32) -> Option<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|line| line.starts_with(name))?;
        line[name.len()..].split_whitespace().next()?.parse().ok()
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// The JSON summary line a service printed (the last line that is a JSON
/// object containing `key`).
fn summary_line(text: &str, key: &str) -> Option<serde_json::Value> {
    text.lines()
        .rev()
        .filter(|line| line.starts_with('{') && line.contains(&format!("\"{key}\"")))
        .find_map(|line| serde_json::from_str(line).ok())
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !done() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn every_service_runs_10000_frames_without_allocating_or_growing() {
    steady_state(Transport::SharedMemory, 10_000);
}

#[test]
fn every_service_runs_3000_frames_over_unix_sockets_without_allocating_or_growing() {
    steady_state(Transport::UnixSocket, 3_000);
}

/// Runs the five services for `frames` radar frames on `transport` and
/// checks their allocations and memory.
fn steady_state(transport: Transport, frames: u64) {
    // One run at a time: two would share the 2 cores and measure an overload.
    static ONE_RUN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_run = ONE_RUN
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let prefix = unique_prefix("steady");
    let ipc_settings = dimrad_ipc::IpcSettings {
        transport,
        ..test_ipc(&prefix)
    };
    let ipc = Ipc::open(&ipc_settings, "steady-state-test").unwrap();
    let events = StairEvents::with_node(&ipc).unwrap();
    let config = repo_path("config/dimrad.toml");
    let common = |extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = vec![
            "--config".into(),
            config.clone(),
            "--ipc-prefix".into(),
            prefix.clone(),
            "--iceoryx2-config".into(),
            ipc_settings.iceoryx2_config.display().to_string(),
            "--ipc-transport".into(),
            transport.name().into(),
        ];
        args.extend(extra.iter().map(|arg| arg.to_string()));
        args
    };
    // The readers and the worker share one clock origin, as `dimrad run`
    // gives them, a little after every process has started.
    let origin = (monotonic_ns() + 3_000_000_000).to_string();
    let monitor = Service::start("deadline-monitor", "dimrad-deadline-monitor", &common(&[]));
    let worker = Service::start(
        "dsp-worker",
        "dimrad-dsp-worker",
        &common(&["--radar-input", "cube", "--clock-origin-ns", &origin]),
    );
    let consumer = Service::start(
        "prosthesis-controller",
        "dimrad-prosthesis-controller",
        &[
            "--ipc-prefix".to_string(),
            prefix.clone(),
            "--iceoryx2-config".to_string(),
            ipc_settings.iceoryx2_config.display().to_string(),
            "--ipc-transport".to_string(),
            transport.name().to_string(),
        ],
    );
    wait_until("the worker and the consumers to subscribe", || {
        ipc.connections::<RadarCubeFrame>().unwrap().subscribers > 0
            && ipc.connections::<ImuSample>().unwrap().subscribers > 0
            // This test, the monitor and the controller.
            && ipc.connections::<StairEvent>().unwrap().subscribers >= 3
    });
    let imu = Service::start(
        "imu-reader",
        "dimrad-imu-reader",
        &common(&[
            "--source",
            "sim",
            "--sim-speed",
            SIM_SPEED,
            "--clock-origin-ns",
            &origin,
        ]),
    );
    let frame_count = frames.to_string();
    let radar = Service::start(
        "radar-reader",
        "dimrad-radar-reader",
        &common(&[
            "--source",
            "sim",
            "--sim-speed",
            SIM_SPEED,
            "--frames",
            &frame_count,
            "--clock-origin-ns",
            &origin,
        ]),
    );
    let services = [radar, imu, worker, monitor, consumer];
    let sample = || -> Vec<Option<(u64, u64)>> {
        services
            .iter()
            .map(|service| memory_kib(service.pid()))
            .collect()
    };
    let mut early = None;
    let mut late = None;
    let mut received = 0u64;
    let started = Instant::now();
    while started.elapsed() < RUN_TIMEOUT {
        let Some(event) = events.receive_timeout(Duration::from_secs(5)).unwrap() else {
            if received > 0 {
                break;
            }
            continue;
        };
        received += 1;
        if early.is_none() && event.radar_sequence + 1 >= EARLY_FRAME {
            early = Some(sample());
        }
        if event.radar_sequence + 1 >= frames {
            // The radar reader lingers 1 s after its last frame; the
            // others run until stopped.
            late = Some(sample());
            break;
        }
    }
    let elapsed = started.elapsed();
    let mut results = Vec::new();
    for service in services {
        let name = service.name;
        let (code, stdout, stderr) = service.stop();
        results.push((name, code, stdout, stderr));
    }
    let early = early.expect("the run reached the early sample");
    let late = late.unwrap_or_else(|| {
        panic!(
            "the run did not reach frame {frames} within {RUN_TIMEOUT:?} ({received} events)\n{}",
            results
                .iter()
                .map(|(name, _, _, stderr)| format!("{name}: {stderr}"))
                .collect::<Vec<_>>()
                .join("\n")
        )
    });
    eprintln!("{received} events in {:.1} s", elapsed.as_secs_f64());
    let mut failures = Vec::new();
    for (((name, code, stdout, stderr), early), late) in results.iter().zip(&early).zip(&late) {
        // Each service's summary: stdout (readers, worker, monitor) or,
        // for the controller, stderr.
        let summary = summary_line(stdout, "steady_state_allocations")
            .or_else(|| summary_line(stderr, "steady_state_allocations"))
            .unwrap_or_else(|| panic!("{name} (exit {code:?}) printed no summary:\n{stderr}"));
        eprintln!("{name}: {summary}");
        assert_eq!(*code, Some(0), "{name} failed:\n{stderr}");
        if summary["steady_state_allocations"] != 0 {
            failures.push(format!(
                "{name} allocated {} times after its warm-up",
                summary["steady_state_allocations"]
            ));
        }
        let (Some((rss_early, hwm_early)), Some((rss_late, hwm_late))) = (early, late) else {
            failures.push(format!("{name}: /proc/PID/status not readable"));
            continue;
        };
        eprintln!("{name}: VmRSS {rss_early} → {rss_late} KiB, VmHWM {hwm_early} → {hwm_late} KiB");
        if *rss_late > rss_early + RSS_TOLERANCE_KIB || *hwm_late > hwm_early + RSS_TOLERANCE_KIB {
            failures.push(format!(
                "{name} grew: VmRSS {rss_early} → {rss_late} KiB, VmHWM {hwm_early} → {hwm_late} \
                 KiB (tolerance {RSS_TOLERANCE_KIB} KiB)"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The run really was the steady state of the whole pipeline.
    let field = |service: &str, key: &str| -> u64 {
        let (_, _, stdout, stderr) = results.iter().find(|r| r.0 == service).unwrap();
        summary_line(stdout, key)
            .or_else(|| summary_line(stderr, key))
            .and_then(|summary| summary[key].as_u64())
            .unwrap_or_else(|| panic!("{service}: no {key}"))
    };
    assert_eq!(field("radar-reader", "frames_published"), frames);
    let processed = field("dsp-worker", "frames_processed");
    assert!(processed >= frames * 95 / 100, "worker: {processed} frames");
    assert!(field("deadline-monitor", "frames_seen") >= frames * 95 / 100);
    assert!(field("prosthesis-controller", "events_received") >= frames * 95 / 100);
    assert!(field("imu-reader", "samples_published") > frames * 19);
    drop(events);
    drop(ipc);
    dimrad_ipc::housekeeping::remove_dead_nodes(&ipc_settings).unwrap();
    assert_nothing_left(&prefix);
}
