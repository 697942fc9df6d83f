//! One `frame` numbering for UART streams (conventions, "UART TLV frames"):
//! the live `uart` source and `dimrad replay` of the same bytes as a
//! recording's `uart.dat` give every frame the same index, whatever the
//! device's frameNumber says (a device already at frame 1000, a frame lost
//! on the wire, a corrupted number); the device's number travels beside it.

use std::time::Duration;

use dimrad_core::tlv::{encode_frame, DetectedPoint, EncodeFrame, SdkVersion};
use dimrad_devices::harness::{receive, subscribe, unique_ipc, ServiceProcess};
use dimrad_devices::iwr1642::{CliReplies, Iwr1642Emulator, Iwr1642Options};
use dimrad_ipc::payload::PointCloudFrame;
use dimrad_system_tests::{dimrad, repo_path, workspace_binary};

/// Frames the device sends.
const FRAMES: u32 = 25;

/// The data-port bytes of the device's `n`-th frame (from 1): numbered from
/// 1000, frame 10 lost on the wire, frame 15's number corrupted.
fn frame_bytes(n: u32) -> Vec<u8> {
    if n == 10 {
        return Vec::new();
    }
    let number = if n == 15 { u32::MAX } else { 999 + n };
    let points = [DetectedPoint {
        x_m: 0.1,
        y_m: 1.0 + n as f32 * 0.01,
        ..DetectedPoint::default()
    }];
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
fn uart_frames_get_the_same_index_live_and_offline() {
    // Live: the real reader against the emulated device.
    let dir = tempfile::tempdir().unwrap();
    let device = Iwr1642Emulator::start(
        &dir.path().join("cli"),
        &dir.path().join("data"),
        Iwr1642Options {
            reject_command: None,
            replies: CliReplies::Prompt,
            frame_period: Duration::from_millis(100),
            data_baud: 921_600,
            frames: Box::new(frame_bytes),
        },
    )
    .unwrap();
    let ipc = unique_ipc("uart-numbering");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let cfg = repo_path("config/iwr1642_dimrad.cfg");
    let reader = ServiceProcess::start(
        workspace_binary("dimrad-radar-reader").to_str().unwrap(),
        &ipc,
        &[
            "--source",
            "uart",
            "--radar-cfg",
            &cfg,
            "--cli-port",
            dir.path().join("cli").to_str().unwrap(),
            "--data-port",
            dir.path().join("data").to_str().unwrap(),
        ],
    );
    let mut live = Vec::new();
    receive(
        &mut subscriber,
        FRAMES as usize - 1,
        Duration::from_secs(20),
        |frame| live.push((frame.header.frame_index, frame.device_frame_number)),
    );
    let finished = reader.terminate();
    drop(device);
    assert_eq!(
        live.len(),
        FRAMES as usize - 1,
        "{live:?}\n{}",
        finished.stderr
    );
    assert_eq!(live[0], (0, 1000), "{live:?}");
    assert_eq!(live[13], (14, u64::from(u32::MAX)), "{live:?}");

    // Offline: the same bytes as a recording's uart.dat.
    let recording = tempfile::tempdir().unwrap();
    let out = recording.path().to_str().unwrap();
    let sim = dimrad(&["sim", "recording", "--out", out, "--frames", "3"]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    std::fs::remove_file(recording.path().join("adc_data.bin")).unwrap();
    let bytes: Vec<u8> = (1..=FRAMES).flat_map(frame_bytes).collect();
    std::fs::write(recording.path().join("uart.dat"), bytes).unwrap();
    let model = repo_path("config/dimrad_model.json");
    let offline = dimrad(&["replay", out, "--json", "--model", &model]);
    assert_eq!(offline.code, 0, "{}", offline.stderr);
    let offline: Vec<u64> = offline
        .json_lines()
        .into_iter()
        .filter(|line| line.get("summary").is_none())
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    let live_indices: Vec<u64> = live.iter().map(|&(index, _)| index).collect();
    assert_eq!(offline, live_indices);
}
