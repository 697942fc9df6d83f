//! The IMU reader as a process: a simulated WT901 on a pseudo-terminal
//! (decoding, checksum errors and resync counted, unplug and replug), a
//! paced imu.csv replay with γ from the inclination filter, and the live
//! simulator's IMU stream.

use std::time::{Duration, Instant};

use dimrad_core::wt901::{encode_wt901_packet, Wt901PacketKind};
use dimrad_devices::harness::{receive, subscribe, unique_ipc, ServiceProcess};
use dimrad_devices::wt901::Wt901Emulator;
use dimrad_ipc::payload::{ImuSample, SourceKind, GAIT_STANCE};
use dimrad_ipc::IpcSettings;

fn start(ipc: &IpcSettings, args: &[&str]) -> ServiceProcess {
    ServiceProcess::start(env!("CARGO_BIN_EXE_dimrad-imu-reader"), ipc, args)
}

/// One output cycle of a module at rest, tilted 20° nose-down: every tenth
/// cycle has a corrupt accel packet, and garbage precedes every cycle.
fn cycle(n: u64) -> Vec<u8> {
    let gamma = (-20f32).to_radians();
    let g_counts = 32768.0 / 16.0; // one g
    let accel = [
        (gamma.sin() * g_counts).round() as i16,
        0,
        (gamma.cos() * g_counts).round() as i16,
        2500,
    ];
    let mut bytes = vec![0x00, 0x55, 0x13]; // a false start byte in the garbage
    let mut accel_packet = encode_wt901_packet(Wt901PacketKind::Accel, accel);
    if n % 10 == 9 {
        accel_packet[3] ^= 0x40;
    }
    bytes.extend(accel_packet);
    bytes.extend(encode_wt901_packet(Wt901PacketKind::Gyro, [0, 0, 0, 2500]));
    bytes.extend(encode_wt901_packet(
        Wt901PacketKind::Angle,
        [0, (20.0 / 180.0 * 32768.0) as i16, 0, 0],
    ));
    bytes
}

#[test]
fn wt901_samples_are_decoded_with_errors_counted_and_a_lost_device_reopened() {
    let dir = tempfile::tempdir().unwrap();
    let port = dir.path().join("wt901");
    let device =
        Wt901Emulator::start(&port, Duration::from_millis(5), u64::MAX, Box::new(cycle)).unwrap();
    let ipc = unique_ipc("wt901");
    let (_node, mut subscriber) = subscribe::<ImuSample>(&ipc);
    let mut reader = start(
        &ipc,
        &[
            "--source",
            "serial",
            "--port",
            port.to_str().unwrap(),
            "--data-timeout-ms",
            "300",
        ],
    );
    let mut last_gamma = 0.0;
    let received = receive(&mut subscriber, 60, Duration::from_secs(10), |sample| {
        assert_eq!(sample.header.source, SourceKind::Device as u32);
        assert!(
            (sample.accel_mps2[2] - 9.2153).abs() < 0.01,
            "{:?}",
            sample.accel_mps2
        );
        assert!(sample.accel_mps2[0] < -3.3);
        assert_eq!(sample.gyro_radps, [0.0; 3]);
        assert_eq!(sample.gait_phase, GAIT_STANCE);
        last_gamma = sample.gamma_rad;
    });
    assert_eq!(received, 60);
    // At rest the filter holds the accelerometer's γ = −20°.
    assert!(
        (last_gamma.to_degrees() + 20.0).abs() < 0.1,
        "γ = {}°",
        last_gamma.to_degrees()
    );
    device.unplug();
    std::thread::sleep(Duration::from_millis(400));
    assert!(reader.is_running());
    device.replug().unwrap();
    let mut reconnects = 0;
    assert_eq!(
        receive(&mut subscriber, 10, Duration::from_secs(10), |s| {
            reconnects = s.stats.reconnects
        }),
        10
    );
    assert_eq!(reconnects, 1);
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    let published = summary["samples_published"].as_u64().unwrap();
    let checksum_errors = summary["checksum_errors"].as_u64().unwrap();
    assert!(checksum_errors >= published / 10 / 2, "{summary}");
    assert!(
        summary["skipped_bytes"].as_u64().unwrap() >= 3 * published,
        "{summary}"
    );
    assert_eq!(summary["reconnects"], 1);
    assert_eq!(summary["steady_state_allocations"], 0, "{summary}");
}

#[test]
fn imu_csv_is_replayed_at_its_sample_times() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("imu.csv");
    let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
    for i in 0..40 {
        text.push_str(&format!("{},0,0,9.80665,0,-0.1,0\n", f64::from(i) * 0.005));
    }
    std::fs::write(&csv, text).unwrap();
    let ipc = unique_ipc("imu-csv");
    let (_node, mut subscriber) = subscribe::<ImuSample>(&ipc);
    let started = Instant::now();
    let mut reader = start(
        &ipc,
        &[
            "--source",
            "csv",
            "--csv",
            csv.to_str().unwrap(),
            "--clock-origin-ns",
            "1000000000",
        ],
    );
    let mut next = 0u64;
    let received = receive(&mut subscriber, 40, Duration::from_secs(10), |sample| {
        assert_eq!(sample.header.source, SourceKind::Replay as u32);
        assert_eq!(sample.header.t_ns, 1_000_000_000 + next * 5_000_000);
        assert_eq!(sample.gyro_radps[1], -0.1);
        assert!(sample.angle_rad[0].is_nan());
        // dγ/dt = −gy = +0.1 rad/s.
        assert!((sample.gamma_rate_radps - 0.1).abs() < 1e-6);
        next += 1;
    });
    assert_eq!(received, 40);
    assert!(started.elapsed() >= Duration::from_millis(190), "paced");
    let finished = reader.wait_exit(Duration::from_secs(5));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert_eq!(finished.summary()["samples_published"], 40);
}

/// The live simulator's IMU stream (a build with the cargo feature `sim`).
#[cfg(feature = "sim")]
mod simulated {
    use super::*;
    use dimrad_devices::harness::repo_path;
    use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns, Stage};
    use dimrad_sim::live::LiveSimSettings;

    #[test]
    fn simulated_samples_are_the_simulations_imu_stream_at_the_imu_rate() {
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("dimrad.toml");
        let cfg = repo_path("config/iwr1642_dimrad.cfg");
        // Two frames per approach: 40 samples, so the 60 below cross into the
        // next approach.
        std::fs::write(
            &config,
            format!(
                "[sim]\nradar_cfg = {:?}\nseed = 5\nframes = 2\n",
                cfg.display().to_string()
            ),
        )
        .unwrap();
        let settings = LiveSimSettings {
            radar_cfg: cfg,
            seed: 5,
            frames: 2,
            ..LiveSimSettings::default()
        };
        let mut expected = settings.open().unwrap();
        let ipc = unique_ipc("imu-sim");
        let (_node, mut subscriber) = subscribe::<ImuSample>(&ipc);
        let origin_ns = monotonic_ns() + 300_000_000;
        let mut reader = ServiceProcess::start_with_config(
            env!("CARGO_BIN_EXE_dimrad-imu-reader"),
            &config,
            &ipc,
            &[
                "--source",
                "sim",
                "--samples",
                "60",
                "--clock-origin-ns",
                &origin_ns.to_string(),
            ],
        );
        let mut next = 0u64;
        let received = receive(&mut subscriber, 60, Duration::from_secs(10), |sample| {
            let want = expected.next_imu_sample().unwrap();
            assert_eq!(sample.header.source, SourceKind::Sim as u32);
            assert_eq!(sample.header.frame_index, next);
            assert_eq!(sample.header.t_ns, sensor_time_ns(origin_ns, want.t_s));
            assert_eq!(sample.accel_mps2, want.accel_mps2, "sample {next}");
            assert_eq!(sample.gyro_radps, want.gyro_radps, "sample {next}");
            assert!(sample.gamma_rad.is_finite());
            let due_ns = sample
                .header
                .trace
                .get_ns(Stage::AcquisitionComplete)
                .unwrap();
            assert!(due_ns >= sample.header.t_ns, "sample {next} early");
            assert!(
                due_ns - sample.header.t_ns < 20_000_000,
                "sample {next} late"
            );
            next += 1;
        });
        assert_eq!(received, 60);
        // 200 Hz: sample 59 is due 295 ms after the origin.
        assert!(monotonic_ns() >= origin_ns + 295_000_000);
        let finished = reader.wait_exit(Duration::from_secs(5));
        assert_eq!(finished.code, Some(0), "{}", finished.stderr);
        let summary = finished.summary();
        assert_eq!(summary["samples_published"], 60, "{summary}");
        assert_eq!(summary["steady_state_allocations"], 0, "{summary}");
    }
}

#[cfg(not(feature = "sim"))]
#[test]
fn without_the_sim_feature_the_sim_source_is_refused_naming_the_feature() {
    dimrad_devices::harness::assert_refused_at_start(
        env!("CARGO_BIN_EXE_dimrad-imu-reader"),
        &unique_ipc("imu-no-sim"),
        &["--source", "sim"],
        "built without its simulator (cargo feature `sim`",
    );
}

#[test]
fn a_wt901_that_sends_only_garbage_is_lost_and_the_log_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let port = dir.path().join("wt901");
    let device =
        Wt901Emulator::start(&port, Duration::from_millis(5), u64::MAX, Box::new(cycle)).unwrap();
    let ipc = unique_ipc("wt901-garble");
    let (_node, mut subscriber) = subscribe::<ImuSample>(&ipc);
    let reader = start(
        &ipc,
        &[
            "--source",
            "serial",
            "--port",
            port.to_str().unwrap(),
            "--data-timeout-ms",
            "200",
        ],
    );
    assert!(receive(&mut subscriber, 10, Duration::from_secs(10), |_| {}) >= 10);
    // Bytes keep coming, but no packet has a valid checksum.
    device.set_garbling(true);
    std::thread::sleep(Duration::from_millis(700));
    device.set_garbling(false);
    let mut reconnects = 0;
    // Samples flow again, from the reopened port (samples sent before the
    // garbage may still be queued ahead of them).
    receive(&mut subscriber, 100, Duration::from_secs(10), |s| {
        reconnects = reconnects.max(s.stats.reconnects)
    });
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert!(reconnects >= 1, "{}", finished.stderr);
    assert!(
        finished
            .stderr
            .contains("no valid reading for 200 ms although")
            && finished.stderr.contains("checksum errors: 100 %"),
        "{}",
        finished.stderr
    );
}

#[test]
fn a_damaged_imu_csv_ends_the_stream_once_with_its_own_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("imu.csv");
    let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
    for i in 0..20 {
        text.push_str(&format!("{},0,0,9.80665,0,0,0\n", f64::from(i) * 0.005));
    }
    text.push_str("0.1,0,0,9.8"); // cut off mid-line
    std::fs::write(&csv, text).unwrap();
    let ipc = unique_ipc("imu-csv-damaged");
    let (_node, mut subscriber) = subscribe::<ImuSample>(&ipc);
    let mut reader = start(
        &ipc,
        &[
            "--source",
            "csv",
            "--csv",
            csv.to_str().unwrap(),
            "--no-pace",
        ],
    );
    let received = receive(&mut subscriber, 20, Duration::from_secs(10), |_| {});
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(received, 20, "the samples before the bad line stand");
    assert_eq!(
        finished.code,
        Some(i32::from(dimrad_runtime::runtime::STREAM_ENDED_EXIT_CODE)),
        "{}",
        finished.stderr
    );
    let summary = finished.summary();
    assert_eq!(summary["samples_published"], 20);
    let error = summary["csv_error"].as_str().unwrap();
    assert!(error.contains("imu.csv") && error.contains("22"), "{error}");
    assert_eq!(
        finished.stderr.matches("the IMU stream ends here").count(),
        1
    );
}
