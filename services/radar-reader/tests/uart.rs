//! The `uart` source against a simulated IWR1642 on pseudo-terminals: the
//! configuration handshake, frames decoded and published intact, garbage
//! counted, a rejected line and a silent device as clear errors, and an
//! unplugged device reconnected and configured again.

mod common;

use std::path::Path;
use std::time::Duration;

use common::{receive, shipped_cfg, start_reader, subscribe, unique_ipc};
use dimrad_core::tlv::{encode_frame, DetectedPoint, EncodeFrame, SdkVersion};
use dimrad_devices::iwr1642::{CliReplies, FrameBytes, Iwr1642Emulator, Iwr1642Options};
use dimrad_ipc::payload::{PointCloudFrame, SourceKind};
use dimrad_ipc::trace::Stage;

/// The points of device frame `n`: 1 to 5 points with coordinates that
/// identify the frame.
fn points_of(n: u32) -> Vec<DetectedPoint> {
    (0..(n % 5 + 1))
        .map(|i| DetectedPoint {
            x_m: n as f32 * 0.01,
            y_m: 1.0 + i as f32 * 0.25,
            z_m: -0.5,
            velocity_mps: Some(i as f32 * 0.1),
            ..DetectedPoint::default()
        })
        .collect()
}

/// SDK 3.x frames (float points, bit-exact through the wire), with
/// `garbage` bytes before every frame.
fn frames(garbage: usize) -> FrameBytes {
    Box::new(move |n| {
        let mut bytes = vec![0x5a; garbage];
        let points = points_of(n);
        let frame = EncodeFrame {
            frame_number: n,
            points: &points,
            ..EncodeFrame::new(SdkVersion::from_word(0x0306_0000))
        };
        encode_frame(&frame, &mut bytes).expect("encodable frame");
        bytes
    })
}

fn options(garbage: usize) -> Iwr1642Options {
    Iwr1642Options {
        reject_command: None,
        replies: CliReplies::Prompt,
        frame_period: Duration::from_millis(20),
        data_baud: 921_600,
        frames: frames(garbage),
    }
}

/// An emulated IWR1642 with its CLI and data ports in `dir` (`cli`, `data`).
fn emulator(dir: &Path, options: Iwr1642Options) -> Iwr1642Emulator {
    Iwr1642Emulator::start(&dir.join("cli"), &dir.join("data"), options).unwrap()
}

fn uart_args<'a>(dir: &'a Path, extra: &[&'a str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "--source",
        "uart",
        "--radar-cfg",
        &shipped_cfg(),
        "--cli-port",
        dir.join("cli").to_str().unwrap(),
        "--data-port",
        dir.join("data").to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn start(
    ipc: &dimrad_ipc::IpcSettings,
    args: &[String],
) -> dimrad_devices::harness::ServiceProcess {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    start_reader(ipc, &args)
}

#[test]
fn frames_are_configured_decoded_published_and_garbage_counted() {
    let dir = tempfile::tempdir().unwrap();
    let device = emulator(dir.path(), options(7));
    let ipc = unique_ipc("uart");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let reader = start(&ipc, &uart_args(dir.path(), &[]));
    let mut last: Option<(u32, u64)> = None;
    let received = receive(&mut subscriber, 20, Duration::from_secs(10), |frame| {
        let number = frame.device_frame_number as u32;
        let index = frame.header.frame_index;
        assert_eq!(frame.header.source, SourceKind::Device as u32);
        assert_eq!(frame.platform, 0xa1642);
        let expected = points_of(number);
        assert_eq!(frame.points().len(), expected.len());
        for (got, want) in frame.points().iter().zip(&expected) {
            assert_eq!((got.x_m, got.y_m, got.z_m), (want.x_m, want.y_m, want.z_m));
            assert_eq!(Some(got.velocity_mps), want.velocity_mps);
            assert!(got.snr_db.is_nan());
        }
        let trace = frame.header.trace;
        assert!(trace
            .between_ns(Stage::AcquisitionComplete, Stage::ReaderPublish)
            .is_some());
        match last {
            // The system's own index: from 0 at the reader's first frame.
            None => assert_eq!(index, 0),
            Some((last_number, last_index)) => {
                assert_eq!(number, last_number + 1, "consecutive device frames");
                assert_eq!(index, last_index + 1, "consecutive indices");
            }
        }
        last = Some((number, index));
    });
    assert_eq!(received, 20);
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    // The whole configuration was sent, in order, then sensorStop on exit.
    let commands = device.commands();
    let cfg = std::fs::read_to_string(shipped_cfg()).unwrap();
    let sent: Vec<&str> = cfg
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('%'))
        .collect();
    assert_eq!(&commands[..sent.len()], &sent[..]);
    assert_eq!(commands.last().map(String::as_str), Some("sensorStop"));
    assert_eq!(device.sensor_starts(), 1);
    // 7 garbage bytes before every frame were skipped and counted.
    let published = summary["frames_published"].as_u64().unwrap();
    assert!(published >= 20);
    assert!(summary["uart_skipped_bytes"].as_u64().unwrap() >= 7 * published);
    assert_eq!(summary["uart_frames_lost"], 0);
    assert_eq!(summary["steady_state_allocations"], 0, "{summary}");
}

#[test]
fn a_rejected_line_stops_with_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let device = emulator(
        dir.path(),
        Iwr1642Options {
            reject_command: Some("profileCfg".into()),
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-reject");
    let mut reader = start(&ipc, &uart_args(dir.path(), &[]));
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(finished.code, Some(2));
    assert!(
        finished.stderr.contains("iwr1642_dimrad.cfg:16: the device rejected `profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 30`: \"Error -1\""),
        "{}",
        finished.stderr
    );
    assert_eq!(device.sensor_starts(), 0);
}

#[test]
fn a_silent_device_is_a_timeout_error() {
    let dir = tempfile::tempdir().unwrap();
    let _device = emulator(
        dir.path(),
        Iwr1642Options {
            replies: CliReplies::Silent,
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-silent");
    let mut reader = start(&ipc, &uart_args(dir.path(), &["--reply-timeout-ms", "200"]));
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(finished.code, Some(2));
    assert!(
        finished
            .stderr
            .contains("iwr1642_dimrad.cfg:10: no answer to `sensorStop` within 200 ms"),
        "{}",
        finished.stderr
    );
}

#[test]
fn an_unplugged_device_is_reconnected_and_configured_again() {
    let dir = tempfile::tempdir().unwrap();
    let device = emulator(dir.path(), options(0));
    let ipc = unique_ipc("uart-unplug");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let mut reader = start(&ipc, &uart_args(dir.path(), &["--data-timeout-ms", "300"]));
    let mut last_before = 0;
    assert_eq!(
        receive(&mut subscriber, 5, Duration::from_secs(10), |frame| {
            last_before = frame.header.frame_index;
        }),
        5
    );
    device.unplug();
    std::thread::sleep(Duration::from_millis(400));
    assert!(
        reader.is_running(),
        "the reader must survive the device loss"
    );
    // Frames already on their way when the cable was pulled (in the pty or
    // the subscriber's queue) count as before the outage.
    receive(
        &mut subscriber,
        usize::MAX,
        Duration::from_millis(100),
        |frame| {
            last_before = frame.header.frame_index;
        },
    );
    device.replug().unwrap();
    let mut reconnects = 0;
    let mut indices = Vec::new();
    let received = receive(&mut subscriber, 5, Duration::from_secs(10), |frame| {
        reconnects = frame.stats.reconnects;
        indices.push(frame.header.frame_index);
    });
    assert_eq!(received, 5);
    assert_eq!(reconnects, 1);
    // The device numbers its frames from 1 again; the indices continue
    // after the outage (≥ 400 ms: at least 3 of the configured 100 ms
    // frame periods skipped) and never go back.
    assert!(
        indices[0] > last_before + 3,
        "{last_before} then {indices:?}"
    );
    assert!(
        indices.windows(2).all(|pair| pair[1] == pair[0] + 1),
        "{indices:?}"
    );
    assert_eq!(device.sensor_starts(), 2, "configuration resent");
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert_eq!(finished.summary()["reconnects"], 1);
    // Renumbering after the reconnect is not frame loss.
    assert_eq!(
        finished.summary()["uart_frames_lost"],
        0,
        "{}",
        finished.stdout
    );
    assert!(
        finished.stderr.contains("radar lost"),
        "{}",
        finished.stderr
    );
}

/// The encoded SDK 3.x frame with header number `number` and the points of
/// device frame `n`.
fn frame_numbered(number: u32, n: u32) -> Vec<u8> {
    let points = points_of(n);
    let frame = EncodeFrame {
        frame_number: number,
        points: &points,
        ..EncodeFrame::new(SdkVersion::from_word(0x0306_0000))
    };
    let mut bytes = Vec::new();
    encode_frame(&frame, &mut bytes).expect("encodable frame");
    bytes
}

#[test]
fn glitched_and_repeated_frame_numbers_never_move_the_index_back_nor_count_as_loss() {
    let dir = tempfile::tempdir().unwrap();
    // Headers carry no checksum: one number corrupted far ahead (29 →
    // 2147483678 → 31 once gave `frames_lost 2147483658`), one backwards,
    // and one frame sent twice.
    let frames: FrameBytes = Box::new(|n| match n {
        5 => frame_numbered(2_147_483_678, n),
        9 => frame_numbered(3, n),
        12 => [frame_numbered(11, 11), frame_numbered(12, 12)].concat(),
        _ => frame_numbered(n, n),
    });
    let device = emulator(
        dir.path(),
        Iwr1642Options {
            frames,
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-glitch");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let reader = start(&ipc, &uart_args(dir.path(), &[]));
    let mut seen = Vec::new();
    let received = receive(&mut subscriber, 16, Duration::from_secs(10), |frame| {
        seen.push((frame.header.frame_index, frame.device_frame_number));
    });
    assert_eq!(received, 16);
    let indices: Vec<u64> = seen.iter().map(|&(index, _)| index).collect();
    assert_eq!(indices, (0..16).collect::<Vec<_>>(), "{seen:?}");
    assert_eq!(seen[4], (4, 2_147_483_678), "the device's number is kept");
    assert_eq!(seen[8], (8, 3));
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    assert_eq!(summary["uart_frames_lost"], 0, "{summary}");
    assert_eq!(summary["uart_frame_number_glitches"], 2, "{summary}");
    assert_eq!(summary["uart_duplicate_frames"], 1, "{summary}");
    drop(device);
}

#[test]
fn a_stale_frame_of_an_earlier_stream_is_flushed_not_published() {
    let dir = tempfile::tempdir().unwrap();
    let device = emulator(dir.path(), options(0));
    // Frame 59 of the stream before: still in the data port's buffer.
    device.inject_data(&frame_numbered(59, 59)).unwrap();
    let ipc = unique_ipc("uart-stale");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let reader = start(&ipc, &uart_args(dir.path(), &[]));
    let mut seen = Vec::new();
    let received = receive(&mut subscriber, 5, Duration::from_secs(10), |frame| {
        seen.push((frame.header.frame_index, frame.device_frame_number));
    });
    assert_eq!(received, 5);
    assert_eq!(seen, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]);
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert_eq!(finished.summary()["uart_frame_number_glitches"], 0);
}

/// The line number of the first line of the shipped configuration that
/// starts with `word`.
fn cfg_line_of(word: &str) -> usize {
    let cfg = std::fs::read_to_string(shipped_cfg()).unwrap();
    cfg.lines()
        .position(|line| line.split_whitespace().next() == Some(word))
        .expect("the word is in the shipped configuration")
        + 1
}

#[test]
fn a_late_answer_to_an_earlier_line_is_not_taken_for_the_next_line() {
    let dir = tempfile::tempdir().unwrap();
    let _device = emulator(
        dir.path(),
        Iwr1642Options {
            reject_command: Some("guiMonitor".into()),
            replies: CliReplies::StrayDoneAfter("channelCfg".into()),
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-late");
    let mut reader = start(&ipc, &uart_args(dir.path(), &[]));
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(finished.code, Some(2));
    let expected = format!(
        "iwr1642_dimrad.cfg:{}: the device rejected `guiMonitor",
        cfg_line_of("guiMonitor")
    );
    assert!(finished.stderr.contains(&expected), "{}", finished.stderr);
}

#[test]
fn a_rejected_sensor_start_stops_with_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let device = emulator(
        dir.path(),
        Iwr1642Options {
            reject_command: Some("sensorStart".into()),
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-start");
    let mut reader = start(&ipc, &uart_args(dir.path(), &[]));
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(finished.code, Some(2));
    let expected = format!(
        "iwr1642_dimrad.cfg:{}: the device rejected `sensorStart",
        cfg_line_of("sensorStart")
    );
    assert!(finished.stderr.contains(&expected), "{}", finished.stderr);
    assert_eq!(device.frames_sent(), 0);
}

#[test]
fn garbage_on_the_cli_port_is_reported_as_garbage_not_as_silence() {
    let dir = tempfile::tempdir().unwrap();
    let _device = emulator(
        dir.path(),
        Iwr1642Options {
            replies: CliReplies::Garbled,
            ..options(0)
        },
    );
    let ipc = unique_ipc("uart-garbled");
    let mut reader = start(&ipc, &uart_args(dir.path(), &["--reply-timeout-ms", "200"]));
    let finished = reader.wait_exit(Duration::from_secs(10));
    assert_eq!(finished.code, Some(2));
    assert!(
        finished.stderr.contains(&format!(
            "iwr1642_dimrad.cfg:{}: the answer to `sensorStop`",
            cfg_line_of("sensorStop")
        )) && finished.stderr.contains("is not the demo's CLI"),
        "{}",
        finished.stderr
    );
    assert!(
        !finished.stderr.contains("no answer"),
        "{}",
        finished.stderr
    );
}
