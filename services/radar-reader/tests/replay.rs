//! The `replay` source: small recordings written with the codecs, replayed
//! paced and unpaced, arrive intact with recording-clock times.

mod common;

use std::time::{Duration, Instant};

use common::{
    receive, shipped_cfg, shipped_layout, start_reader, stream_of, subscribe, test_cube, unique_ipc,
};
use dimrad_core::tlv::{encode_frame, DetectedPoint, EncodeFrame, SdkVersion};
use dimrad_ipc::payload::{as_complex, PointCloudFrame, RadarCubeFrame, SourceKind};

const ORIGIN_NS: u64 = 5_000_000_000;

fn recording() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(shipped_cfg(), dir.path().join("radar.cfg")).unwrap();
    dir
}

#[test]
fn adc_data_is_replayed_at_the_frame_period_and_a_partial_frame_ignored() {
    let layout = shipped_layout();
    let dir = recording();
    let mut adc = stream_of(layout, 5);
    adc.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 8]); // a cut-off sixth frame
    std::fs::write(dir.path().join("adc_data.bin"), adc).unwrap();
    let ipc = unique_ipc("replay-adc");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    let start = Instant::now();
    let mut reader = start_reader(
        &ipc,
        &[
            "--source",
            "replay",
            "--recording",
            dir.path().to_str().unwrap(),
            "--clock-origin-ns",
            &ORIGIN_NS.to_string(),
        ],
    );
    let mut next = 0;
    let received = receive(&mut subscriber, 5, Duration::from_secs(10), |cube| {
        assert_eq!(cube.header.source, SourceKind::Replay as u32);
        assert_eq!(cube.header.frame_index, next);
        // Frame i at i · 100 ms of the recording (frameCfg periodicity).
        assert_eq!(cube.header.t_ns, ORIGIN_NS + next * 100_000_000);
        assert!(cube.is_complete());
        assert_eq!(
            as_complex(cube.samples()),
            test_cube(layout, next as usize).as_slice()
        );
        next += 1;
    });
    assert_eq!(received, 5);
    // Paced: frame 4 is due 400 ms after the start.
    assert!(
        start.elapsed() >= Duration::from_millis(400),
        "{:?}",
        start.elapsed()
    );
    let finished = reader.wait_exit(Duration::from_secs(5));
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    assert_eq!(summary["replay_trailing_bytes"], 8);
    assert!(
        finished.stderr.contains("partial frame"),
        "{}",
        finished.stderr
    );
}

#[test]
fn uart_dat_frames_get_the_system_index_and_glitched_numbers_neither_wait_nor_repeat() {
    let dir = recording();
    let mut uart = vec![0xee; 13]; // a capture starts mid-frame
                                   // Frame 42 was lost on the wire; one header's number is corrupted to
                                   // 0xFFFFFFFF (it once made a paced replay wait for 13.6 years), and
                                   // frame 44 arrives twice.
    let frame_numbers = [40u32, 41, 43, u32::MAX, 44, 44, 45];
    for (position, &number) in frame_numbers.iter().enumerate() {
        let points = [DetectedPoint {
            x_m: position as f32 / 100.0,
            y_m: 2.0,
            ..DetectedPoint::default()
        }];
        let frame = EncodeFrame {
            frame_number: number,
            points: &points,
            ..EncodeFrame::new(SdkVersion::from_word(0x0306_0000))
        };
        encode_frame(&frame, &mut uart).unwrap();
    }
    uart.extend_from_slice(&[0x02, 0x01, 0x04]); // and ends mid-frame
    std::fs::write(dir.path().join("uart.dat"), uart).unwrap();
    let ipc = unique_ipc("replay-uart");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    // Paced: the glitched number must not be a time to wait for.
    let start = std::time::Instant::now();
    let mut reader = start_reader(
        &ipc,
        &[
            "--source",
            "replay",
            "--recording",
            dir.path().to_str().unwrap(),
            "--clock-origin-ns",
            &ORIGIN_NS.to_string(),
        ],
    );
    let mut seen = Vec::new();
    let received = receive(&mut subscriber, 6, Duration::from_secs(10), |frame| {
        let index = frame.header.frame_index;
        assert_eq!(frame.header.t_ns, ORIGIN_NS + index * 100_000_000);
        seen.push((
            index,
            frame.device_frame_number,
            (frame.points()[0].x_m * 100.0).round() as u32,
        ));
    });
    assert_eq!(received, 6);
    // The system's index from 0 with the lost frame as a gap; the device's
    // number kept beside it; the repeat of 44 dropped.
    assert_eq!(
        seen,
        [
            (0, 40, 0),
            (1, 41, 1),
            (3, 43, 2),
            (4, u64::from(u32::MAX), 3),
            (5, 44, 4),
            (6, 45, 6)
        ]
    );
    let finished = reader.wait_exit(Duration::from_secs(5));
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    assert_eq!(summary["uart_skipped_bytes"], 13 + 3);
    assert_eq!(summary["uart_frames_lost"], 1);
    assert_eq!(summary["uart_frame_number_glitches"], 1);
    assert_eq!(summary["uart_duplicate_frames"], 1);
}
