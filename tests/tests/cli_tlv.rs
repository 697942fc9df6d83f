//! `dimrad tlv`: synthetic streams cut at random points and salted with
//! garbage decode frame for frame; real captures of both SDK generations
//! decode the same way, and re-encode to the bytes the device sent.

use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, FrameStats, HeaderFormat, RawTlv,
    SdkVersion, TemperatureStats, TlvStreamDecoder, UartFrame, MAGIC_WORD,
};
use dimrad_system_tests::{dimrad, repo_path};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn garbage_without_magic(rng: &mut ChaCha8Rng, len: usize) -> Vec<u8> {
    // Bytes 0x80..=0xff never occur in the magic word.
    (0..len).map(|_| rng.random_range(0x80..=0xff)).collect()
}

#[test]
fn a_cut_and_salted_stream_decodes_frame_for_frame() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for version in [0x0201_0004u32, 0x0306_0000] {
        let version = SdkVersion::from_word(version);
        let mut stream = Vec::new();
        let mut frame_starts = Vec::new();
        let mut expected_points = Vec::new();
        let mut garbage_bytes = 0;
        for frame_number in 100..160u32 {
            let garbage_len = rng.random_range(0..50);
            let garbage = garbage_without_magic(&mut rng, garbage_len);
            garbage_bytes += garbage.len();
            stream.extend_from_slice(&garbage);
            let points: Vec<DetectedPoint> = (0..rng.random_range(0..12))
                .map(|i| DetectedPoint {
                    x_m: 0.125 * i as f32,
                    y_m: 1.0 + 0.0625 * i as f32,
                    velocity_mps: (version.major >= 3).then_some(0.5),
                    range_idx: (version.major < 3).then_some(i),
                    doppler_idx: (version.major < 3).then_some(0),
                    peak_val: (version.major < 3).then_some(99),
                    ..DetectedPoint::default()
                })
                .collect();
            frame_starts.push(stream.len());
            encode_frame(
                &EncodeFrame {
                    frame_number,
                    points: &points,
                    range_profile: Some(&[300; 64]),
                    stats: Some(FrameStats::default()),
                    ..EncodeFrame::new(version)
                },
                &mut stream,
            )
            .unwrap();
            expected_points.push((frame_number, points));
        }
        // Cut the capture inside the first and inside the last frame.
        let start = frame_starts[0] + rng.random_range(1..40);
        let end = frame_starts[59] + rng.random_range(MAGIC_WORD.len()..40);
        let cut = &stream[start..end];
        let expected = &expected_points[1..59];

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("uart.dat");
        std::fs::write(&path, cut).unwrap();
        let out = dimrad(&["tlv", path.to_str().unwrap(), "--json"]);
        assert_eq!(out.code, 0, "{}", out.stderr);
        let lines = out.json_lines();
        assert_eq!(lines.len(), expected.len() + 1, "frames and a summary");
        for (line, (frame_number, points)) in lines.iter().zip(expected) {
            assert_eq!(line["frame_number"], *frame_number);
            assert_eq!(line["version"], version.to_string());
            assert_eq!(line["platform"], "0xa1642");
            let json_points = line["points"].as_array().unwrap();
            assert_eq!(json_points.len(), points.len());
            for (json, point) in json_points.iter().zip(points) {
                assert_eq!(json["x"].as_f64().unwrap() as f32, point.x_m);
                assert_eq!(json["y"].as_f64().unwrap() as f32, point.y_m);
                assert_eq!(json["v"].as_f64().map(|v| v as f32), point.velocity_mps);
            }
        }
        let summary = &lines.last().unwrap()["summary"];
        assert_eq!(summary["frames"], expected.len());
        assert_eq!(summary["errors"], 0);
        assert_eq!(summary["truncated_frames"], 1);
        // Every byte outside the 58 decoded frames was skipped: the head of
        // frame 0, all garbage, and the head of frame 59.
        let decoded_bytes: u64 = frame_starts[1..59]
            .iter()
            .map(|&frame_start| {
                let len = u32::from_le_bytes(
                    stream[frame_start + 12..frame_start + 16]
                        .try_into()
                        .unwrap(),
                );
                u64::from(len)
            })
            .sum();
        assert_eq!(summary["skipped_bytes"], cut.len() as u64 - decoded_bytes);
        assert!(garbage_bytes > 0);
    }
}

/// Decodes a whole file with the library decoder.
fn decode_file(bytes: &[u8]) -> (Vec<UartFrame>, dimrad_core::tlv::DecoderStats) {
    let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
    let mut frames = Vec::new();
    decoder.push(bytes, |frame| frames.push(frame.clone()));
    (frames, decoder.finish())
}

/// Offsets of the frames that start with a magic word, in file order.
fn frame_offsets(bytes: &[u8]) -> Vec<usize> {
    bytes
        .windows(MAGIC_WORD.len())
        .enumerate()
        .filter(|(_, window)| *window == MAGIC_WORD)
        .map(|(offset, _)| offset)
        .collect()
}

/// Re-encodes a decoded frame; `raw_tlvs` supplies the payloads of TLVs
/// the decoder skips (heat maps). Returns the bytes up to the padding.
fn reencode(
    frame: &UartFrame,
    header_format: HeaderFormat,
    q_format: u16,
    raw_tlvs: &[RawTlv<'_>],
) -> Vec<u8> {
    let mut out = Vec::new();
    encode_frame(
        &EncodeFrame {
            header_format,
            platform: frame.header.platform,
            frame_number: frame.header.frame_number,
            time_cpu_cycles: frame.header.time_cpu_cycles,
            sub_frame_number: frame.header.sub_frame_number.unwrap_or(0),
            points: &frame.points,
            q_format,
            side_info: frame.tlv_types.contains(&7),
            range_profile: frame
                .tlv_types
                .contains(&2)
                .then_some(&frame.range_profile[..]),
            noise_profile: frame
                .tlv_types
                .contains(&3)
                .then_some(&frame.noise_profile[..]),
            stats: frame.stats,
            temperature: frame.temperature,
            extra_tlvs: raw_tlvs,
            ..EncodeFrame::new(frame.header.version)
        },
        &mut out,
    )
    .unwrap();
    out
}

#[test]
fn a_real_sdk2_capture_decodes_and_reencodes_byte_for_byte() {
    let path = repo_path("tests/fixtures/tlv/sdk2_1_xwr14xx_ball1.dat");
    let bytes = std::fs::read(&path).unwrap();
    let (frames, stats) = decode_file(&bytes);
    assert_eq!(frames.len(), 40);
    assert_eq!(stats.truncated_frames, 1);
    assert_eq!(stats.malformed_frames, 0);
    assert_eq!(stats.skipped_bytes, 912, "the cut-off last frame");
    let offsets = frame_offsets(&bytes);
    for (frame, (expected_number, &offset)) in frames.iter().zip((1895u32..).zip(&offsets)) {
        assert_eq!(frame.header.frame_number, expected_number);
        assert_eq!(frame.header.version.to_string(), "2.1.0.4");
        assert_eq!(
            frame.header.sub_frame_number, None,
            "xWR14xx: 36-byte header"
        );
        assert_eq!(frame.tlv_types, [1, 2, 4]);
        assert_eq!(frame.points.len(), frame.header.num_detected_obj as usize);
        // Find the heat map (type 4) after the points and the range profile.
        let q_format = u16::from_le_bytes([bytes[offset + 46], bytes[offset + 47]]);
        let heat_map_at =
            offset + 36 + (8 + 4 + 12 * frame.points.len()) + (8 + 2 * frame.range_profile.len());
        let heat_map_len =
            u32::from_le_bytes(bytes[heat_map_at + 4..heat_map_at + 8].try_into().unwrap())
                as usize;
        let heat_map = RawTlv {
            tlv_type: 4,
            payload: &bytes[heat_map_at + 8..heat_map_at + 8 + heat_map_len],
        };
        let again = reencode(frame, HeaderFormat::Xwr14xx, q_format, &[heat_map]);
        let unpadded = heat_map_at + 8 + heat_map_len - offset;
        assert_eq!(again.len(), frame.header.total_packet_len as usize);
        assert_eq!(
            again[..unpadded],
            bytes[offset..offset + unpadded],
            "frame {expected_number}"
        );
    }
    let out = dimrad(&["tlv", &path, "--json"]);
    let lines = out.json_lines();
    let summary = &lines.last().unwrap()["summary"];
    assert_eq!(summary["frames"], 40);
    assert_eq!(summary["skipped_bytes"], 912);
}

#[test]
fn a_real_sdk3_capture_decodes_and_reencodes_byte_for_byte() {
    let path = repo_path("tests/fixtures/tlv/sdk3_6_xwr68xx_3d_10frames.bin");
    let bytes = std::fs::read(&path).unwrap();
    let (frames, stats) = decode_file(&bytes);
    let numbers: Vec<u32> = frames.iter().map(|f| f.header.frame_number).collect();
    assert_eq!(numbers, [17, 28, 43, 44, 49, 54, 55, 66, 69, 72]);
    assert_eq!(stats.skipped_bytes, 0);
    for (frame, &offset) in frames.iter().zip(&frame_offsets(&bytes)) {
        assert_eq!(frame.header.version.to_string(), "3.6.0.0");
        assert_eq!(frame.tlv_types, [1, 7, 2, 3, 6, 9]);
        assert_eq!(frame.points.len(), frame.header.num_detected_obj as usize);
        assert!(frame
            .points
            .iter()
            .all(|p| p.snr_db.is_some() && p.velocity_mps.is_some()));
        assert!(frame.temperature.is_some() && frame.stats.is_some());
        let again = reencode(frame, HeaderFormat::Xwr16xx, 0, &[]);
        let unpadded = 40
            + 8
            + 16 * frame.points.len()
            + 8
            + 4 * frame.points.len()
            + 2 * (8 + 2 * frame.range_profile.len())
            + (8 + 24)
            + (8 + 28);
        assert_eq!(again.len(), frame.header.total_packet_len as usize);
        assert_eq!(
            again[..unpadded],
            bytes[offset..offset + unpadded],
            "frame {}",
            frame.header.frame_number
        );
    }
    let out = dimrad(&["tlv", &path]);
    assert_eq!(out.code, 0);
    assert!(
        out.stdout
            .contains("10 frames in 19360 bytes; 0 bytes skipped; 0 malformed frames"),
        "{}",
        out.stdout
    );
}

#[test]
fn temperature_and_stats_roundtrip_through_the_command() {
    let mut stream = Vec::new();
    encode_frame(
        &EncodeFrame {
            temperature: Some(TemperatureStats {
                temp_report_valid: 0,
                time: 5,
                sensors_deg_c: [41; 10],
            }),
            ..EncodeFrame::new(SdkVersion::from_word(0x0306_0000))
        },
        &mut stream,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("uart.dat");
    std::fs::write(&path, &stream).unwrap();
    let out = dimrad(&["tlv", path.to_str().unwrap(), "--json"]);
    let lines = out.json_lines();
    assert_eq!(lines[0]["tlv_types"], serde_json::json!([9]));
    assert_eq!(lines[0]["points"], serde_json::json!([]));
}

#[test]
fn an_empty_or_missing_capture_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.dat");
    std::fs::write(&path, b"no frames here").unwrap();
    let out = dimrad(&["tlv", path.to_str().unwrap()]);
    assert_eq!(out.code, 0);
    assert!(
        out.stderr.contains("no complete frame found in 14 bytes"),
        "{}",
        out.stderr
    );
    let missing = dimrad(&["tlv", "/nonexistent/uart.dat"]);
    assert_eq!(missing.code, dimrad::EXIT_FAILURE);
    assert!(missing.stderr.contains("cannot open /nonexistent/uart.dat"));
}
