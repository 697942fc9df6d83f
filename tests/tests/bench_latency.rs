//! `dimrad bench latency` end to end on a few frames (the benchmark itself
//! is not run in CI: docs/latency.md).

use std::process::{Command, Stdio};

use dimrad_system_tests::{repo_path, repo_root, workspace_binary};

#[test]
fn a_short_bench_runs_the_pipeline_and_writes_json_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("latency.json");
    let png = dir.path().join("latency.png");
    // The shipped settings, and a SCHED_FIFO priority for the consumer,
    // which the bench's consumer takes and must not pass on to the
    // services it starts.
    let config = dir.path().join("dimrad.toml");
    std::fs::write(
        &config,
        std::fs::read_to_string(repo_path("config/dimrad.toml")).unwrap()
            + "\n[prosthesis_controller.realtime]\nfifo_priority = 1\n",
    )
    .unwrap();
    let bench = Command::new(workspace_binary("dimrad"))
        .current_dir(repo_root())
        .args(["bench", "latency", "--frames", "50", "--mode", "real-rate"])
        .arg("--config")
        .arg(&config)
        .args(["--iceoryx2-config", &repo_path("config/iceoryx2.toml")])
        .arg("--json")
        .arg(&json)
        .arg("--plot")
        .arg(&png)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let bench_pid = u64::from(bench.id());
    let output = bench.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(
        table.contains("end_to_end") && table.contains("targets:"),
        "{table}"
    );
    // Every receiving end of the bench makes the set-up of the pipeline's
    // receiver it stands in for.
    for (end, service) in [
        ("consumer", "dimrad-prosthesis-controller"),
        ("paced-cube", "dimrad-dsp-worker"),
        ("paced-imu", "dimrad-dsp-worker"),
        ("paced-event", "dimrad-prosthesis-controller"),
        ("reference-cube", "dimrad-dsp-worker"),
        ("reference-socket-cube", "dimrad-dsp-worker"),
        ("reference-imu", "dimrad-dsp-worker"),
        ("reference-event", "dimrad-prosthesis-controller"),
        ("reference-socket-event", "dimrad-prosthesis-controller"),
    ] {
        let line = format!("dimrad bench {end} (standing in for {service}): ");
        assert!(stderr.contains(&line), "{line}\n{stderr}");
    }
    // The consumer got its priority where the system permits it (else it
    // warned); either way the services it started began with normal
    // scheduling and kept it (the shipped settings ask for no priority).
    let consumer_fifo = stderr.contains(
        "dimrad bench consumer (standing in for dimrad-prosthesis-controller): real-time set-up: \
         memory locked, SCHED_FIFO priority 1",
    ) || stderr.contains(
        "dimrad bench consumer (standing in for dimrad-prosthesis-controller): real-time set-up: \
         memory not locked, SCHED_FIFO priority 1",
    );
    assert!(
        consumer_fifo || stderr.contains("SCHED_FIFO priority 1 not permitted"),
        "{stderr}"
    );
    for service in [
        "dimrad-dsp-worker",
        "dimrad-deadline-monitor",
        "dimrad-radar-reader",
    ] {
        let set_up = stderr
            .lines()
            .find(|line| line.contains(&format!("{service}: real-time set-up: ")))
            .unwrap_or_else(|| panic!("{service}: no set-up line\n{stderr}"));
        assert!(set_up.contains("SCHED_OTHER"), "{set_up}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mode = &report["modes"][0];
    assert_eq!(mode["mode"], "real_rate");
    assert_eq!(mode["frames_requested"], 50);
    assert!(mode["events_received"].as_u64().unwrap() >= 45, "{mode}");
    let end_to_end = &mode["latency"]["end_to_end"];
    assert!(end_to_end["p50_us"].as_f64().unwrap() > 0.0, "{end_to_end}");
    // The machine's stall probe ran through the run on every CPU, and the
    // misses it sets beside its stalls are the run's over budget and
    // silences.
    let machine = &mode["machine_stalls"];
    let wakeups = machine["wakeup_lateness"]["count"].as_u64().unwrap();
    assert!(wakeups > 1_000, "{machine}");
    let cpus = machine["per_cpu"].as_array().unwrap();
    assert_eq!(
        cpus.len(),
        report["cpus"].as_u64().unwrap() as usize,
        "{machine}"
    );
    let misses = &mode["deadline_misses"];
    assert_eq!(
        machine["misses_measured"].as_u64().unwrap(),
        misses["over_budget"].as_u64().unwrap() + misses["silent_producer"].as_u64().unwrap(),
        "{machine} {misses}"
    );
    assert!(
        machine["misses_explained_by_stalls"].as_u64().unwrap()
            <= machine["misses_measured"].as_u64().unwrap()
    );
    assert!(
        table.contains("deadline misses explained by stalls"),
        "{table}"
    );
    // Every reference stream is sent by a peer process of its own and
    // received by the bench; each accounts for all of its frames (1 kHz on
    // a shared VM may drop a few from a subscriber's buffer: counted).
    let mut senders = Vec::new();
    let streams = [
        "iceoryx2_cube",
        "unix_socket_cube",
        "iceoryx2_imu",
        "iceoryx2_event",
        "unix_socket_event",
    ];
    for stream in streams {
        let hop = &report["reference"][stream];
        let count = hop["latency"]["count"].as_u64().unwrap();
        let lost = hop["frames_lost"].as_u64().unwrap();
        assert_eq!(count + lost, 50, "{stream}: {hop}");
        assert!(count > 0, "{stream}: {hop}");
        senders.push(hop["sender_pid"].as_u64().unwrap());
    }
    // The raw hops paced like the pipeline (10 Hz), from its first event
    // on: each accounts for all of its frames too (a receiver starved for
    // seconds by the shared VM's host drops the oldest: counted).
    for stream in ["iceoryx2_cube", "iceoryx2_imu", "iceoryx2_event"] {
        let hop = &mode["paced_reference"][stream];
        let count = hop["latency"]["count"].as_u64().unwrap();
        let lost = hop["frames_lost"].as_u64().unwrap();
        assert_eq!(count + lost, 49, "{stream}: {hop}");
        assert!(count > 0, "{stream}: {hop}");
        senders.push(hop["sender_pid"].as_u64().unwrap());
    }
    let mut distinct = senders.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), senders.len(), "{senders:?}");
    assert!(
        senders.iter().all(|&pid| pid != 0 && pid != bench_pid),
        "{senders:?}, bench {bench_pid}"
    );
    let ratio = &report["pipeline_over_raw_hops"]["real_rate"];
    assert_eq!(ratio["baseline"], "paced", "{ratio}");
    assert!(ratio["end_to_end_over_raw_hops"]["p50"].as_f64().unwrap() > 0.0);
    // The same pipeline on the copying transport, right after it.
    let copying = &report["modes"][1];
    assert_eq!(copying["mode"], "real_rate_unix_socket");
    assert_eq!(copying["transport"], "unix-socket");
    assert_eq!(mode["transport"], "shared-memory");
    assert!(
        copying["events_received"].as_u64().unwrap() >= 45,
        "{copying}"
    );
    assert!(copying["paced_reference"].is_null(), "{copying}");
    let versus = &report["copying_over_zero_copy"]["real_rate_unix_socket"];
    assert_eq!(versus["shared_memory"], "real_rate", "{versus}");
    assert!(
        versus["end_to_end"]["p50"].as_f64().unwrap() > 0.0,
        "{versus}"
    );
    assert!(
        table.contains("real_rate_unix_socket / real_rate: end to end p50"),
        "{table}"
    );
    let png = std::fs::read(&png).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000);
}

#[test]
fn the_reference_peer_is_hidden_and_fails_with_a_clear_error() {
    let help = Command::new(workspace_binary("dimrad"))
        .args(["bench", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("latency") && !help.contains("reference-peer"),
        "{help}"
    );
    // A peer whose bench is not listening: an error naming the socket, no
    // frame sent, no hang.
    let dir = tempfile::tempdir().unwrap();
    let socket = dir.path().join("nobody.sock");
    let output = Command::new(workspace_binary("dimrad"))
        .args(["bench", "reference-peer", "--hop", "unix-socket"])
        .args(["--frames", "5", "--interval-ns", "1000000", "--socket"])
        .arg(&socket)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("cannot connect to") && stderr.contains("nobody.sock"),
        "{stderr}"
    );
    assert!(output.stdout.is_empty(), "{:?}", output.stdout);
}

#[test]
fn the_reference_peer_makes_the_real_time_set_up_of_the_service_it_stands_in_for() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("dimrad.toml");
    // CPUs no machine here has: each is a warning line of the peer whose
    // service's section names it, and the peer runs on.
    std::fs::write(
        &config,
        "[realtime]\nlock_memory = false\n\
         [imu_reader.realtime]\ncpus = [1023]\n\
         [dsp_worker.realtime]\ncpus = [1022]\n",
    )
    .unwrap();
    // Without the iceoryx2 arguments every stream fails, after its set-up.
    let peer = |hop: &str, config: &std::path::Path| {
        let output = Command::new(workspace_binary("dimrad"))
            .args(["bench", "reference-peer", "--hop", hop])
            .args(["--frames", "1", "--interval-ns", "1000000", "--config"])
            .arg(config)
            .output()
            .unwrap();
        assert!(!output.status.success());
        assert!(output.stdout.is_empty(), "{:?}", output.stdout);
        String::from_utf8_lossy(&output.stderr).into_owned()
    };
    // The cube stream's peer takes the radar reader's settings: [realtime]
    // alone here.
    let cube = peer("iceoryx2-cube", &config);
    assert!(
        cube.contains(
            "dimrad bench reference-peer iceoryx2-cube (standing in for dimrad-radar-reader): \
             real-time set-up: memory not locked"
        ) && cube.contains("needs --iceoryx2-config")
            && !cube.contains("not applied"),
        "{cube}"
    );
    // The IMU stream's, the IMU reader's own section.
    let imu = peer("iceoryx2-imu", &config);
    assert!(
        imu.contains(
            "dimrad bench reference-peer iceoryx2-imu (standing in for dimrad-imu-reader): \
             CPU affinity 1023 not applied"
        ) && imu.contains("(standing in for dimrad-imu-reader): real-time set-up")
            && imu.contains("needs --iceoryx2-config"),
        "{imu}"
    );
    // The event stream's, the DSP worker's.
    let event = peer("iceoryx2-event", &config);
    assert!(
        event.contains(
            "dimrad bench reference-peer iceoryx2-event (standing in for dimrad-dsp-worker): \
             CPU affinity 1022 not applied"
        ) && event.contains("needs --iceoryx2-config"),
        "{event}"
    );
    // A priority out of range in any section stops every peer before it
    // sends anything, naming the file, the line and the key.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[dsp_worker.realtime]\nfifo_priority = 120\n").unwrap();
    for hop in ["iceoryx2-cube", "iceoryx2-event"] {
        let refused = peer(hop, &bad);
        assert!(
            refused.contains("bad.toml:2: dsp_worker.realtime.fifo_priority = 120")
                && !refused.contains("needs --iceoryx2-config"),
            "{refused}"
        );
    }
}

#[test]
fn the_max_cube_bench_settings_name_a_profile_that_fills_a_cube_frame() {
    use dimrad_core::radar_config::RadarConfig;
    use dimrad_ipc::payload::{check_cube_capacity, MAX_CUBE_SAMPLES};
    let profile = "config/bench/iwr1642_max_cube.cfg";
    let text = std::fs::read_to_string(repo_path(profile)).unwrap();
    let radar = RadarConfig::parse(&text, profile).unwrap();
    let layout = radar.raw_frame_layout().unwrap();
    assert_eq!(layout.complex_samples_per_frame(), MAX_CUBE_SAMPLES);
    check_cube_capacity(layout).unwrap();
    // Every process that reads a radar profile gets this one.
    let settings: toml::Table = std::fs::read_to_string(repo_path("config/bench/max-cube.toml"))
        .unwrap()
        .parse()
        .unwrap();
    for section in ["radar_reader", "sim", "dsp_worker"] {
        assert_eq!(
            settings[section]["radar_cfg"].as_str(),
            Some(profile),
            "[{section}]"
        );
    }
}

#[test]
fn the_fifo_bench_settings_give_each_service_its_systemd_units_priority() {
    let settings: toml::Table =
        std::fs::read_to_string(repo_path("config/bench/fifo-priorities.toml"))
            .unwrap()
            .parse()
            .unwrap();
    for (section, unit) in [
        ("radar_reader", "dimrad-radar-reader"),
        ("imu_reader", "dimrad-imu-reader"),
        ("dsp_worker", "dimrad-dsp-worker"),
        ("deadline_monitor", "dimrad-deadline-monitor"),
        ("prosthesis_controller", "dimrad-prosthesis-controller"),
    ] {
        let unit_text =
            std::fs::read_to_string(repo_path(&format!("config/systemd/{unit}.service"))).unwrap();
        let unit_priority = unit_text
            .lines()
            .find_map(|line| line.strip_prefix("CPUSchedulingPriority="))
            .and_then(|value| value.trim().parse::<i64>().ok())
            .unwrap_or_else(|| panic!("{unit}: no CPUSchedulingPriority"));
        assert_eq!(
            settings[section]["realtime"]["fifo_priority"].as_integer(),
            Some(unit_priority),
            "[{section}.realtime] against {unit}.service"
        );
    }
}

#[test]
fn every_bench_settings_file_resolves_for_every_service_and_downstream_first_rises_along_the_chain()
{
    use dimrad_runtime::realtime::RealtimeService;
    let priority = |file: &str, service: RealtimeService| {
        let path = std::path::PathBuf::from(repo_path(file));
        dimrad_settings::Settings::read(&path)
            .unwrap_or_else(|error| panic!("{file}: {error}"))
            .realtime_settings(service)
            .unwrap()
            .fifo_priority
    };
    // Every settings file a documented bench command passes (config/bench).
    fn toml_files_under(dir: &std::path::Path, found: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                toml_files_under(&path, found);
            } else if path.extension().is_some_and(|ext| ext == "toml") {
                let relative = path.strip_prefix(repo_root()).unwrap();
                found.push(relative.to_str().unwrap().to_owned());
            }
        }
    }
    let mut files = Vec::new();
    toml_files_under(&repo_root().join("config/bench"), &mut files);
    assert!(files.len() >= 6, "{files:?}");
    for file in &files {
        for service in RealtimeService::ALL {
            priority(file, service);
        }
    }
    // Each receiver above its sender: readers → worker → consumer.
    let file = "config/bench/fifo-downstream-first.toml";
    let reader = priority(file, RealtimeService::RadarReader);
    assert_eq!(priority(file, RealtimeService::ImuReader), reader);
    let worker = priority(file, RealtimeService::DspWorker);
    let consumer = priority(file, RealtimeService::ProsthesisController);
    assert!(0 < reader && reader < worker && worker < consumer);
}

#[test]
fn the_bench_with_the_bridge_runs_beside_the_run_without_and_measures_the_bridge_hop() {
    let dir = tempfile::tempdir().unwrap();
    let setup = dimrad_system_tests::bridge_setup(dir.path(), "bench-bridge", "raw");
    let output = Command::new(workspace_binary("dimrad"))
        .current_dir(repo_root())
        .args(["bench", "latency", "--frames", "50", "--mode", "real-rate"])
        .args(["--transport", "shared-memory", "--bridge"])
        .args([
            "--bridge-endpoint",
            &setup.endpoint,
            "--config",
            &setup.config,
        ])
        .args(["--iceoryx2-config", &repo_path("config/iceoryx2.toml")])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let table = String::from_utf8_lossy(&output.stdout);
    for run in ["\nreal_rate (", "\nreal_rate_bridge ("] {
        assert!(table.contains(run), "{run}\n{table}");
    }
    let hop = table
        .lines()
        .find(|line| line.starts_with("bridge hop (event publish"))
        .unwrap_or_else(|| panic!("no bridge hop line:\n{table}"));
    let events: usize = hop
        .split(": ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{hop}"));
    assert!((25..=50).contains(&events), "{hop}");
    // The bridge's summary: every event of its run forwarded.
    assert!(
        stderr.contains("{\"stair_events_forwarded\":50,"),
        "{stderr}"
    );
}
