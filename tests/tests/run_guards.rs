//! What the running system guarantees against a misconfigured or silent
//! sensor, a second instance and a slow display: never a silent wrong
//! event, never a frame held or lost for no reason.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use dimrad_client::{RadarFault, StairEvents, StairStatus};
use dimrad_system_tests::{
    dimrad, repo_path, repo_root, sim_recording, summary, test_ipc, unique_prefix,
    workspace_binary, SystemRun,
};

/// The options every service process of a test gets.
fn service_args(prefix: &str) -> Vec<String> {
    vec![
        "--config".into(),
        repo_path("config/dimrad.toml"),
        "--iceoryx2-config".into(),
        repo_path("config/iceoryx2.toml"),
        "--ipc-prefix".into(),
        prefix.into(),
    ]
}

#[test]
fn cubes_of_another_profile_than_the_workers_are_counted_sensor_faults() {
    let dir = tempfile::tempdir().unwrap();
    let recording = sim_recording(dir.path(), 6, 5);
    let prefix = unique_prefix("layout");
    let events = StairEvents::open(&test_ipc(&prefix), "layout-consumer").unwrap();
    // The worker is configured for 512 samples per chirp, the recording
    // (the sensor) has 144.
    let worker = Command::new(workspace_binary("dimrad-dsp-worker"))
        .current_dir(repo_root())
        .args(service_args(&prefix))
        .args(["--radar-input", "cube", "--model", "", "--frames", "6"])
        .arg("--radar-cfg")
        .arg(repo_path("config/bench/iwr1642_max_cube.cfg"))
        // Plain log lines, so that a field reads `held_back=5`.
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let probe = dimrad_ipc::Ipc::open(&test_ipc(&prefix), "layout-probe").unwrap();
    let connected = Instant::now();
    while probe
        .connections::<dimrad_ipc::payload::RadarCubeFrame>()
        .unwrap()
        .subscribers
        == 0
    {
        assert!(connected.elapsed() < Duration::from_secs(20), "no worker");
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut readers = Vec::new();
    for (binary, source) in [
        ("dimrad-imu-reader", ["--source", "csv", "--csv"]),
        ("dimrad-radar-reader", ["--source", "replay", "--recording"]),
    ] {
        let input = if binary == "dimrad-imu-reader" {
            format!("{recording}/imu.csv")
        } else {
            recording.clone()
        };
        readers.push(
            Command::new(workspace_binary(binary))
                .current_dir(repo_root())
                .args(service_args(&prefix))
                .args(source)
                .arg(input)
                .arg("--no-pace")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
    }
    let mut seen = Vec::new();
    while seen.len() < 6 {
        let event = events
            .receive_timeout(Duration::from_secs(20))
            .unwrap()
            .expect("an event per frame");
        seen.push(event);
    }
    for event in &seen {
        assert_eq!(event.stair_status(), Some(StairStatus::SensorFault));
        assert_eq!(
            RadarFault::from_code(event.radar_fault),
            Some(RadarFault::LayoutMismatch)
        );
        assert_eq!(event.radar_missing_bytes, 0);
        assert!(event.initial.get().is_none() && event.fused.get().is_none());
    }
    let output = worker.wait_with_output().unwrap();
    for mut reader in readers {
        let _ = reader.kill();
        let _ = reader.wait();
    }
    let log = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let worker_summary = summary(&stdout, "frames_processed");
    assert_eq!(
        worker_summary["radar_layout_mismatches"], 6,
        "{worker_summary}"
    );
    assert_eq!(worker_summary["sensor_faults"], 6, "{worker_summary}");
    // Rate-limited: the first is logged, the other five are held back,
    // counted, and reported when the worker stops.
    assert_eq!(
        log.matches("a radar frame of another layout").count(),
        1,
        "logged once: {log}"
    );
    assert_eq!(
        worker_summary["log_messages_held_back"], 5,
        "{worker_summary}"
    );
    assert!(
        log.lines()
            .any(|line| line.contains("radar_layout_mismatch")
                && line.contains("held_back=5")
                && line.contains("held back since the last one logged")),
        "{log}"
    );
}

#[test]
fn a_second_run_on_the_same_prefix_is_refused_and_the_first_runs_on_untouched() {
    let prefix = unique_prefix("twice");
    let first = SystemRun::start(&prefix, &["--json"]);
    assert!(
        first.wait_for(Duration::from_secs(30), |run| run.events().len() >= 5),
        "{}",
        first.log()
    );
    let second = dimrad(&[
        "run",
        "--config",
        &repo_path("config/dimrad.toml"),
        "--iceoryx2-config",
        &repo_path("config/iceoryx2.toml"),
        "--ipc-prefix",
        &prefix,
        "--duration-s",
        "2",
        "--model",
        &repo_path("config/dimrad_model.json"),
    ]);
    assert_eq!(second.code, 1, "{}", second.stderr);
    assert!(
        second.stderr.contains(&format!(
            "dimrad run is already running with service prefix \"{prefix}\""
        )) && second
            .stderr
            .contains(&format!("(process {})", first.pid())),
        "{}",
        second.stderr
    );
    // A service started on its own beside the running system is refused too.
    let worker = Command::new(workspace_binary("dimrad-dsp-worker"))
        .current_dir(repo_root())
        .args(service_args(&prefix))
        .output()
        .unwrap();
    assert_eq!(worker.status.code(), Some(2));
    let worker_log = String::from_utf8_lossy(&worker.stderr);
    assert!(
        worker_log.contains("dimrad-dsp-worker is already running"),
        "{worker_log}"
    );
    let shown = first.events().len();
    assert!(
        first.wait_for(Duration::from_secs(20), |run| run.events().len()
            >= shown + 10),
        "{}",
        first.log()
    );
    let mut first = first;
    assert_eq!(first.terminate(), Some(0), "{}", first.log());
    let frames: Vec<u64> = first
        .events()
        .iter()
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(frames, (0..frames.len() as u64).collect::<Vec<_>>());
    let worker = summary(&first.log(), "frames_processed");
    assert_eq!(worker["imu_samples_lost"], 0, "{worker}");
    assert_eq!(worker["radar_frames_lost"], 0, "{worker}");
}

#[test]
fn with_an_empty_imu_log_every_frame_runs_on_time_as_an_imu_fault() {
    let dir = tempfile::tempdir().unwrap();
    let recording = sim_recording(dir.path(), 20, 5);
    std::fs::write(
        dir.path().join("imu.csv"),
        "t_s,ax,ay,az,gx,gy,gz\n".as_bytes(),
    )
    .unwrap();
    let prefix = unique_prefix("no-imu");
    let mut run = SystemRun::start(
        &prefix,
        &["--source", "replay", "--recording", &recording, "--json"],
    );
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    let events = run.events();
    let frames: Vec<u64> = events
        .iter()
        .map(|e| e["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(
        frames,
        (0..20).collect::<Vec<_>>(),
        "frames {frames:?}\n{}",
        run.log()
    );
    let held: Vec<f64> = events
        .iter()
        .map(|e| e["latency"]["dsp_us"].as_f64().unwrap())
        .collect();
    for event in &events {
        assert_eq!(event["status"], "sensor_fault", "{event}");
        assert_eq!(event["imu_fault"], "no_data", "{event}");
    }
    // The first frame waits the hold limit (300 ms) for an IMU reader that
    // may still be starting; every later one runs at once.
    assert!(
        held.iter().skip(2).all(|&dsp_us| dsp_us < 25_000.0),
        "frames held without an IMU (dsp µs): {held:?}"
    );
    let log = run.log();
    assert_eq!(log.matches("the IMU is silent").count(), 1, "{log}");
    let worker = summary(&log, "frames_processed");
    assert_eq!(worker["radar_frames_lost"], 0, "{worker}");
    assert_eq!(worker["sensor_faults"], 20, "{worker}");
}

#[test]
fn an_unpaced_replay_waits_for_a_slow_display_and_it_misses_no_event() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 60;
    let recording = sim_recording(dir.path(), frames, 5);
    let prefix = unique_prefix("slow-display");
    let mut child = Command::new(workspace_binary("dimrad"))
        .current_dir(repo_root())
        .arg("run")
        .args(service_args(&prefix))
        .args(["--source", "replay", "--no-pace", "--json", "--recording"])
        .arg(&recording)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    // A pipe of one page: the display blocks on its writes while this
    // reader is slow, as a loaded machine or a slow pipe makes it.
    // SAFETY: fcntl on a descriptor this process owns.
    unsafe {
        libc::fcntl(
            std::os::fd::AsRawFd::as_raw_fd(&stdout),
            libc::F_SETPIPE_SZ,
            4096,
        )
    };
    let stderr = child.stderr.take().unwrap();
    let log = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut { stderr }, &mut text).unwrap();
        text
    });
    let mut lines = Vec::new();
    for line in BufReader::new(stdout).lines() {
        lines.push(line.unwrap());
        std::thread::sleep(Duration::from_millis(40));
    }
    let status = child.wait().unwrap();
    let log = log.join().unwrap();
    assert!(status.success(), "{log}");
    assert_eq!(lines.len(), frames as usize, "{log}");
    assert!(
        log.contains(&format!("{frames} stair events, 0 missed by this display")),
        "{log}"
    );
}

#[test]
fn record_refuses_a_directory_that_is_not_empty_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("truth.jsonl"), "{}\n").unwrap();
    let prefix = unique_prefix("record-full");
    let config = repo_path("config/dimrad.toml");
    let out_arg = out.display().to_string();
    let radar_cfg = repo_path("config/iwr1642_dimrad.cfg");
    let ipc_args = [
        "--config",
        &config,
        "--iceoryx2-config",
        &repo_path("config/iceoryx2.toml"),
        "--ipc-prefix",
        &prefix,
    ];
    let record = |extra: &[&str]| {
        let mut args = vec![
            "record",
            "--out",
            &out_arg,
            "--wait-s",
            "0.2",
            "--radar-cfg",
            &radar_cfg,
        ];
        args.extend(ipc_args);
        args.extend(extra);
        dimrad(&args)
    };
    let refused = record(&[]);
    assert_eq!(refused.code, 1, "{}", refused.stderr);
    assert!(
        refused.stderr.contains("the directory is not empty") && refused.stderr.contains("--force"),
        "{}",
        refused.stderr
    );
    assert!(out.join("truth.jsonl").exists(), "nothing was touched");
    // With --force but no system running: refused before anything is
    // removed, naming the prefix.
    let no_system = record(&["--force"]);
    assert_eq!(no_system.code, 1, "{}", no_system.stderr);
    assert!(
        no_system.stderr.contains("no running system publishes")
            && no_system.stderr.contains(&prefix),
        "{}",
        no_system.stderr
    );
    assert!(out.join("truth.jsonl").exists(), "nothing was touched");
    // The monitor too waits, then says there is no system.
    let mut args = vec!["monitor", "--wait-s", "0.2"];
    args.extend(ipc_args);
    let monitor = dimrad(&args);
    assert_eq!(monitor.code, 1, "{}", monitor.stderr);
    assert!(
        monitor.stderr.contains("no running system publishes"),
        "{}",
        monitor.stderr
    );
    // A running system: --force empties the directory and records into it.
    let run = SystemRun::start(&prefix, &["--json"]);
    assert!(
        run.wait_for(Duration::from_secs(30), |run| !run.events().is_empty()),
        "{}",
        run.log()
    );
    let forced = record(&["--force", "--duration-s", "1"]);
    assert_eq!(forced.code, 0, "{}", forced.stderr);
    assert!(!out.join("truth.jsonl").exists(), "the old files are gone");
    assert!(out.join("meta.toml").exists() && out.join("adc_data.bin").exists());
    drop(run);
}
