//! Encode → cut into random chunks, with random garbage between frames →
//! decode gives back exactly the frames that were encoded.

use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, FrameStats, HeaderFormat, RawTlv,
    SdkVersion, TemperatureStats, TlvStreamDecoder, UartFrame, MAGIC_WORD,
};
use proptest::prelude::*;

/// One frame's content, owned, so that proptest can generate it.
#[derive(Debug, Clone)]
struct FrameSpec {
    version: SdkVersion,
    header_format: HeaderFormat,
    frame_number: u32,
    q_format: u16,
    points: Vec<DetectedPoint>,
    side_info: bool,
    range_profile: Option<Vec<u16>>,
    stats: Option<FrameStats>,
    temperature: Option<TemperatureStats>,
    unknown_tlv: Option<(u32, Vec<u8>)>,
    padding_byte: u8,
}

impl FrameSpec {
    fn encode_into(&self, out: &mut Vec<u8>) {
        let extra: Vec<RawTlv<'_>> = self
            .unknown_tlv
            .iter()
            .map(|(tlv_type, payload)| RawTlv {
                tlv_type: *tlv_type,
                payload,
            })
            .collect();
        let frame = EncodeFrame {
            header_format: self.header_format,
            platform: match self.header_format {
                HeaderFormat::Xwr16xx => 0xa1642,
                HeaderFormat::Xwr14xx => 0xa1443,
            },
            frame_number: self.frame_number,
            points: &self.points,
            q_format: self.q_format,
            side_info: self.side_info,
            range_profile: self.range_profile.as_deref(),
            stats: self.stats,
            temperature: self.temperature,
            extra_tlvs: &extra,
            padding_byte: self.padding_byte,
            ..EncodeFrame::new(self.version)
        };
        encode_frame(&frame, out).expect("generated frames are encodable");
    }

    /// What the decoder must hand out for this frame.
    fn assert_decoded_as(&self, decoded: &UartFrame) {
        assert_eq!(decoded.header.version, self.version);
        assert_eq!(decoded.header.frame_number, self.frame_number);
        assert_eq!(decoded.header.num_detected_obj as usize, self.points.len());
        assert_eq!(
            decoded.header.sub_frame_number.is_some(),
            self.header_format == HeaderFormat::Xwr16xx
        );
        assert_eq!(decoded.points, self.points);
        assert_eq!(
            decoded.range_profile,
            self.range_profile.clone().unwrap_or_default()
        );
        assert_eq!(decoded.stats, self.stats);
        assert_eq!(decoded.temperature, self.temperature);
        let mut types = Vec::new();
        if !self.points.is_empty() {
            types.push(1);
            if self.side_info {
                types.push(7);
            }
        }
        types.extend(self.range_profile.iter().map(|_| 2));
        types.extend(self.stats.iter().map(|_| 6));
        types.extend(self.temperature.iter().map(|_| 9));
        types.extend(self.unknown_tlv.iter().map(|(tlv_type, _)| *tlv_type));
        assert_eq!(decoded.tlv_types, types);
    }
}

/// Points whose every field survives the layout exactly: Q-format values
/// for SDK 2.x, floats and side info for SDK 3.x.
fn points(
    version: SdkVersion,
    q_format: u16,
    side_info: bool,
) -> BoxedStrategy<Vec<DetectedPoint>> {
    let scale = 1.0 / f32::from(1u16 << q_format);
    let point = (
        any::<[i16; 3]>(),
        any::<u16>(),
        any::<i16>(),
        any::<u16>(),
        -20.0f32..20.0,
        any::<[i16; 2]>(),
    )
        .prop_map(
            move |(xyz, range_idx, doppler_idx, peak_val, velocity, side)| {
                if version.major < 3 {
                    DetectedPoint {
                        x_m: f32::from(xyz[0]) * scale,
                        y_m: f32::from(xyz[1]) * scale,
                        z_m: f32::from(xyz[2]) * scale,
                        range_idx: Some(range_idx),
                        doppler_idx: Some(doppler_idx),
                        peak_val: Some(peak_val),
                        ..DetectedPoint::default()
                    }
                } else {
                    DetectedPoint {
                        x_m: f32::from(xyz[0]) * 1e-3,
                        y_m: f32::from(xyz[1]) * 1e-3,
                        z_m: f32::from(xyz[2]) * 1e-3,
                        velocity_mps: Some(velocity),
                        snr_db: side_info.then(|| f32::from(side[0]) * 0.1),
                        noise_db: side_info.then(|| f32::from(side[1]) * 0.1),
                        ..DetectedPoint::default()
                    }
                }
            },
        );
    prop::collection::vec(point, 0..40).boxed()
}

fn frame_spec() -> impl Strategy<Value = FrameSpec> {
    let version = prop_oneof![
        Just(SdkVersion::from_word(0x0102_0000)),
        Just(SdkVersion::from_word(0x0201_0004)),
        Just(SdkVersion::from_word(0x0302_0004)),
        Just(SdkVersion::from_word(0x0305_0004)),
    ];
    (version, 0u16..=15, any::<bool>()).prop_flat_map(|(version, q_format, side_info)| {
        let side_info = side_info && version.major >= 3;
        (
            prop_oneof![Just(HeaderFormat::Xwr16xx), Just(HeaderFormat::Xwr14xx)],
            any::<u32>(),
            points(version, q_format, side_info),
            prop::option::of(prop::collection::vec(any::<u16>(), 0..300)),
            prop::option::of(any::<[u32; 6]>().prop_map(|w| FrameStats {
                inter_frame_processing_time: w[0],
                transmit_output_time: w[1],
                inter_frame_processing_margin: w[2],
                inter_chirp_processing_margin: w[3],
                active_frame_cpu_load: w[4],
                inter_frame_cpu_load: w[5],
            })),
            prop::option::of((any::<i32>(), any::<u32>(), any::<[i16; 10]>()).prop_map(
                |(valid, time, sensors)| TemperatureStats {
                    temp_report_valid: valid,
                    time,
                    sensors_deg_c: sensors,
                },
            )),
            prop::option::of((10u32..1000, prop::collection::vec(any::<u8>(), 0..200))),
            any::<u8>(),
        )
            .prop_map(
                move |(
                    header_format,
                    frame_number,
                    points,
                    range_profile,
                    stats,
                    temperature,
                    unknown_tlv,
                    padding_byte,
                )| FrameSpec {
                    version,
                    header_format,
                    frame_number,
                    q_format,
                    points,
                    side_info,
                    range_profile,
                    stats,
                    temperature,
                    unknown_tlv,
                    padding_byte,
                },
            )
    })
}

/// Garbage that cannot contain a magic word (its bytes never follow the
/// magic word's sequence far enough), so that every frame boundary is real.
fn garbage() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(any::<u8>(), 0..80).prop_map(|mut bytes| {
        for window_start in 0..bytes.len().saturating_sub(MAGIC_WORD.len() - 1) {
            if bytes[window_start..window_start + MAGIC_WORD.len()] == MAGIC_WORD {
                bytes[window_start] = 0;
            }
        }
        bytes
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn frames_survive_random_chunking_and_garbage(
        frames in prop::collection::vec((garbage(), frame_spec()), 1..8),
        trailing_garbage in garbage(),
        chunk_sizes in prop::collection::vec(1usize..300, 1..50),
    ) {
        let mut stream = Vec::new();
        let mut garbage_bytes = trailing_garbage.len();
        for (garbage, frame) in &frames {
            stream.extend_from_slice(garbage);
            garbage_bytes += garbage.len();
            frame.encode_into(&mut stream);
        }
        stream.extend_from_slice(&trailing_garbage);

        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut decoded = Vec::new();
        let mut rest = &stream[..];
        for size in chunk_sizes.iter().cycle() {
            if rest.is_empty() {
                break;
            }
            let (chunk, later) = rest.split_at((*size).min(rest.len()));
            decoder.push(chunk, |frame| decoded.push(frame.clone()));
            rest = later;
        }
        let stats = decoder.finish();

        prop_assert_eq!(decoded.len(), frames.len());
        for ((_, sent), got) in frames.iter().zip(&decoded) {
            sent.assert_decoded_as(got);
        }
        prop_assert_eq!(stats.frames as usize, frames.len());
        prop_assert_eq!(stats.malformed_frames, 0);
        prop_assert_eq!(stats.skipped_bytes as usize, garbage_bytes);
        prop_assert_eq!(stats.bytes_in as usize, stream.len());
    }

    #[test]
    fn one_byte_at_a_time_decodes_the_same(frame in frame_spec(), lead in garbage()) {
        let mut stream = lead.clone();
        frame.encode_into(&mut stream);
        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut decoded = Vec::new();
        for byte in &stream {
            decoder.push(std::slice::from_ref(byte), |got| decoded.push(got.clone()));
        }
        prop_assert_eq!(decoded.len(), 1);
        frame.assert_decoded_as(&decoded[0]);
        prop_assert_eq!(decoder.finish().skipped_bytes as usize, lead.len());
    }
}
