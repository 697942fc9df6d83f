//! The bridge to other machines, end to end: `dimrad run --bridge` on
//! simulated sensors, remote subscribers in processes of their own over
//! 127.0.0.1 (each test on a port of its own), the one-way property, and
//! remote subscribers that come late, stall or vanish.

use std::time::{Duration, Instant};

use dimrad_client::remote::RemoteStairEvents;
use dimrad_client::{wire, StairEvent};
use dimrad_ipc::events::DeadlineReport;
use dimrad_ipc::Ipc;
use dimrad_system_tests::{
    assert_nothing_left, bridge_setup, repo_path, summary, test_ipc, unique_prefix, BridgeSetup,
    SystemRun,
};
use serde_json::Value;
use zenoh::Wait;

/// The shipped model.
fn model() -> String {
    repo_path("config/dimrad_model.json")
}

/// `dimrad run --bridge --json` on the simulated sensors with `setup`'s
/// settings, waited for until the bridge is ready and events flow.
fn run_with_bridge(setup: &BridgeSetup, prefix: &str, extra: &[&str]) -> SystemRun {
    let model = model();
    let mut args = vec!["--bridge", "--json", "--model", &model];
    args.extend_from_slice(extra);
    let run = SystemRun::spawn("run", &setup.config, prefix, &args);
    let ready = run.wait_for(Duration::from_secs(60), |run| {
        run.log().contains("bridge ready") && !run.events().is_empty()
    });
    assert!(ready, "the bridge never got ready:\n{}", run.log());
    run
}

/// `dimrad monitor --remote` of `setup`'s bridge, in a process of its own.
fn remote_monitor(setup: &BridgeSetup, prefix: &str, args: &[&str]) -> SystemRun {
    let mut all = vec![
        "--remote",
        setup.endpoint.as_str(),
        "--leg-id",
        setup.leg_id.as_str(),
        "--json",
    ];
    all.extend_from_slice(args);
    SystemRun::spawn("monitor", &setup.config, prefix, &all)
}

fn frames(events: &[Value]) -> Vec<u64> {
    events
        .iter()
        .map(|event| event["frame"].as_u64().expect("frame"))
        .collect()
}

fn assert_consecutive(frames: &[u64], what: &str) {
    assert!(!frames.is_empty(), "{what}: no event");
    let expected: Vec<u64> = (frames[0]..frames[0] + frames.len() as u64).collect();
    assert_eq!(frames, expected, "{what}: not consecutive");
}

/// What the leg's own processes say they lost or missed: all must be 0.
fn assert_leg_undisturbed(log: &str) {
    let worker = summary(log, "frames_processed");
    for key in ["radar_frames_lost", "publish_errors", "imu_samples_lost"] {
        assert_eq!(worker[key], 0, "worker {key}: {worker}");
    }
    let monitor = summary(log, "frames_seen");
    let misses: Vec<&str> = log
        .lines()
        .filter(|line| line.contains("deadline misses in this report window"))
        .collect();
    for key in [
        "frames_dropped",
        "events_lost",
        "misses_over_budget",
        "misses_gap",
        "misses_silent",
    ] {
        assert_eq!(
            monitor[key],
            0,
            "deadline monitor {key}: {monitor}\n{}",
            misses.join("\n")
        );
    }
    let bridge = summary(log, "stair_events_forwarded");
    assert_eq!(bridge["publish_errors"], 0, "{bridge}");
    assert_eq!(bridge["samples_lost"], 0, "{bridge}");
    assert!(
        !log.contains("restarting"),
        "a service was restarted:\n{log}"
    );
}

#[test]
fn a_remote_monitor_receives_50_consecutive_events_equal_to_the_display() {
    let dir = tempfile::tempdir().unwrap();
    let setup = bridge_setup(dir.path(), "bridge-equal", "raw");
    let prefix = unique_prefix("bridge-equal");
    let mut run = run_with_bridge(&setup, &prefix, &[]);
    let mut remote = remote_monitor(&setup, &prefix, &["--count", "50"]);
    assert_eq!(
        remote.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}\n--- the run:\n{}",
        remote.log(),
        run.log()
    );
    assert_eq!(run.terminate(), Some(0), "{}", run.log());
    let received = remote.events();
    assert_eq!(received.len(), 50, "{}", remote.log());
    assert_consecutive(&frames(&received), "the remote monitor");
    assert!(
        remote.log().contains("50 events shown, 0 missed"),
        "{}",
        remote.log()
    );
    let shown = run.events();
    let first_shown = frames(&shown)[0];
    for remote_event in &received {
        let frame = remote_event["frame"].as_u64().unwrap();
        let local = &shown[usize::try_from(frame - first_shown).unwrap()];
        let (mut local, mut remote_event) = (local.clone(), remote_event.clone());
        // The hops up to the event's publication are the leg's stamps, the
        // same on both sides; the last hop is each display's own (a remote
        // one on another clock does not stamp it).
        for latency in [&mut local["latency"], &mut remote_event["latency"]] {
            let latency = latency.as_object_mut().expect("latency");
            latency.remove("delivery_us");
            latency.remove("end_to_end_us");
        }
        assert_eq!(remote_event["latency"].as_object().unwrap().len(), 4);
        assert_eq!(remote_event, local, "frame {frame}");
    }
    assert_leg_undisturbed(&run.log());
    assert_nothing_left(&prefix);
}

/// A forged stair event: a frame index and time the leg never makes.
fn forged_event(i: u64) -> StairEvent {
    let mut event = StairEvent::EMPTY;
    event.header.sequence = i;
    event.header.frame_index = 1_000_000 + i;
    event.t_s = -1.0;
    event
}

#[test]
fn a_zenoh_publication_on_the_bridge_keys_changes_nothing_on_the_leg() {
    let dir = tempfile::tempdir().unwrap();
    let setup = bridge_setup(dir.path(), "bridge-oneway", "raw");
    let prefix = unique_prefix("bridge-oneway");
    let mut run = run_with_bridge(&setup, &prefix, &[]);
    // A reader of the bridge's key, to see that the forged samples do reach
    // the bridge's zenoh session (else the test could not fail).
    let witness = RemoteStairEvents::connect(&setup.endpoint, &setup.leg_id).unwrap();
    let session = zenoh::open(dimrad_client::remote::client_config(&setup.endpoint).unwrap())
        .wait()
        .unwrap();
    let keys = [
        wire::key::<StairEvent>(&setup.leg_id),
        wire::key::<DeadlineReport>(&setup.leg_id),
        wire::key::<dimrad_ipc::events::StairTargets>(&setup.leg_id),
        format!("dimrad/{}/stairs/events/event", setup.leg_id),
    ];
    let publishers: Vec<_> = keys
        .iter()
        .map(|key| session.declare_publisher(key.clone()).wait().unwrap())
        .collect();
    let mut forged_seen = 0;
    let mut i = 0;
    let until = Instant::now() + Duration::from_secs(3);
    while Instant::now() < until {
        let event = forged_event(i);
        for publisher in &publishers {
            publisher
                .put(wire::bytes_of(&event).to_vec())
                .encoding(zenoh::bytes::Encoding::from(
                    wire::raw_encoding::<StairEvent>(),
                ))
                .attachment(wire::attachment::<StairEvent>())
                .wait()
                .unwrap();
        }
        i += 1;
        std::thread::sleep(Duration::from_millis(10));
        while let Ok(Some(event)) = witness.try_receive() {
            forged_seen += u64::from(event.header.frame_index >= 1_000_000);
        }
    }
    assert!(
        forged_seen > 0,
        "the forged samples never reached the bridge"
    );
    // The leg's services have one publisher each: the leg's own.
    let ipc = Ipc::open(&test_ipc(&prefix), "oneway-check").unwrap();
    assert_eq!(ipc.connections::<StairEvent>().unwrap().publishers, 1);
    assert_eq!(ipc.connections::<DeadlineReport>().unwrap().publishers, 1);
    drop(ipc);
    drop((publishers, session, witness));
    assert_eq!(run.terminate(), Some(0), "{}", run.log());
    let shown = frames(&run.events());
    assert_eq!(
        shown,
        (0..shown.len() as u64).collect::<Vec<_>>(),
        "the display's events do not start at frame 0:\n{}",
        run.log()
    );
    assert!(run
        .events()
        .iter()
        .all(|event| event["t_s"].as_f64() >= Some(0.0)));
    let log = run.log();
    assert_leg_undisturbed(&log);
    // The worker's events are all the events the leg saw.
    let worker = summary(&log, "frames_processed");
    let monitor = summary(&log, "frames_seen");
    assert_eq!(
        monitor["frames_seen"], worker["events_published"],
        "{monitor}"
    );
    assert_nothing_left(&prefix);
}

fn signal(process: &SystemRun, signal: libc::c_int) {
    // SAFETY: kill(2) on our own, not yet reaped child.
    assert_eq!(
        unsafe { libc::kill(process.pid() as libc::pid_t, signal) },
        0
    );
}

#[test]
fn remote_subscribers_that_come_late_stall_or_vanish_change_nothing_on_the_leg() {
    let dir = tempfile::tempdir().unwrap();
    let setup = bridge_setup(dir.path(), "bridge-stall", "raw");
    let prefix = unique_prefix("bridge-stall");
    let mut run = run_with_bridge(&setup, &prefix, &["--duration-s", "16"]);
    // Late: the run has been publishing for a while.
    std::thread::sleep(Duration::from_secs(2));
    let late = remote_monitor(&setup, &prefix, &[]);
    // Stalled: stopped whole (its socket fills up), then killed (the
    // connection vanishes without a goodbye).
    let stalled = remote_monitor(&setup, &prefix, &[]);
    // Leaves cleanly after a while.
    let mut leaving = remote_monitor(&setup, &prefix, &[]);
    assert!(
        stalled.wait_for(Duration::from_secs(20), |m| !m.events().is_empty()),
        "{}",
        stalled.log()
    );
    signal(&stalled, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(leaving.terminate(), Some(0), "{}", leaving.log());
    std::thread::sleep(Duration::from_secs(5));
    signal(&stalled, libc::SIGKILL);
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    drop(stalled);
    let received = frames(&late.events());
    assert!(received.len() >= 50, "{received:?}\n{}", late.log());
    assert_consecutive(&received, "the late remote monitor");
    let shown = frames(&run.events());
    assert_eq!(
        shown,
        (0..shown.len() as u64).collect::<Vec<_>>(),
        "the display's events do not start at frame 0:\n{}",
        run.log()
    );
    assert!(
        received[0] > 0,
        "the late monitor came before the first event"
    );
    assert!(
        received.iter().all(|frame| shown.contains(frame)),
        "the remote monitor saw frames the display did not"
    );
    assert_leg_undisturbed(&run.log());
    drop(late);
    assert_nothing_left(&prefix);
}

#[test]
fn with_json_encoding_dashboards_get_the_display_s_json_and_raw_readers_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let setup = bridge_setup(dir.path(), "bridge-json", "json");
    // With the target lists too.
    let settings = std::fs::read_to_string(&setup.config).unwrap();
    assert!(settings.contains("targets = false"));
    std::fs::write(
        &setup.config,
        settings.replace("targets = false", "targets = true"),
    )
    .unwrap();
    let prefix = unique_prefix("bridge-json");
    let mut run = run_with_bridge(&setup, &prefix, &[]);
    let session = zenoh::open(dimrad_client::remote::client_config(&setup.endpoint).unwrap())
        .wait()
        .unwrap();
    let events = session
        .declare_subscriber(wire::key::<StairEvent>(&setup.leg_id))
        .wait()
        .unwrap();
    let reports = session
        .declare_subscriber(wire::key::<DeadlineReport>(&setup.leg_id))
        .wait()
        .unwrap();
    let targets = session
        .declare_subscriber(wire::key::<dimrad_ipc::events::StairTargets>(&setup.leg_id))
        .wait()
        .unwrap();
    let raw_reader = RemoteStairEvents::connect(&setup.endpoint, &setup.leg_id).unwrap();
    let mut received = Vec::new();
    while received.len() < 10 {
        let sample = events
            .recv_timeout(Duration::from_secs(20))
            .unwrap()
            .expect("a JSON event");
        assert_eq!(
            sample.encoding().to_string(),
            "application/json;dimrad.StairEvent"
        );
        let attachment = sample.attachment().unwrap().to_bytes();
        assert_eq!(&attachment[..], b"dimrad.layout-version=2");
        received.push(serde_json::from_slice::<Value>(&sample.payload().to_bytes()).unwrap());
    }
    let report = reports
        .recv_timeout(Duration::from_secs(20))
        .unwrap()
        .expect("a JSON report");
    let report: Value = serde_json::from_slice(&report.payload().to_bytes()).unwrap();
    assert!(report["frames_seen"].as_u64().unwrap() > 0, "{report}");
    assert_eq!(report["hops"].as_array().unwrap().len(), 5, "{report}");
    let target_list = targets
        .recv_timeout(Duration::from_secs(20))
        .unwrap()
        .expect("a JSON target list");
    assert_eq!(
        target_list.encoding().to_string(),
        "application/json;dimrad.StairTargets"
    );
    let target_list: Value = serde_json::from_slice(&target_list.payload().to_bytes()).unwrap();
    assert!(target_list["targets"].is_array(), "{target_list}");
    let error = raw_reader
        .receive_timeout(Duration::from_secs(20))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("encoding application/json;dimrad.StairEvent")
            && error.contains("expected application/octet-stream;dimrad.StairEvent"),
        "{error}"
    );
    drop((events, reports, targets, session, raw_reader));
    assert_eq!(run.terminate(), Some(0), "{}", run.log());
    let shown = run.events();
    assert_consecutive(&frames(&received), "the JSON samples");
    for sample in &received {
        let frame = sample["frame"].as_u64().unwrap();
        let mut local = shown[usize::try_from(frame).unwrap()].clone();
        let mut sample = sample.clone();
        // The display stamps its own receipt; the bridge publishes the
        // event as published.
        assert!(sample["latency"]["delivery_us"].is_null(), "{sample}");
        for latency in [&mut local["latency"], &mut sample["latency"]] {
            let latency = latency.as_object_mut().unwrap();
            latency.remove("delivery_us");
            latency.remove("end_to_end_us");
        }
        assert_eq!(sample, local, "frame {frame}");
    }
    assert_leg_undisturbed(&run.log());
    let bridge = summary(&run.log(), "stair_events_forwarded");
    assert!(bridge["targets_forwarded"].as_u64() > Some(0), "{bridge}");
    assert_nothing_left(&prefix);
}
