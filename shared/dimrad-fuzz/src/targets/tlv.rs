//! The UART TLV stream: valid SDK 2.x/3.x and xWR14xx frames, mutated, or
//! noise, pushed in random chunks into one long-lived decoder. After each
//! input: every byte pushed is in a decoded frame or was skipped, and the
//! decoder never buffers more than its packet limit.

use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, SdkVersion, TlvStreamDecoder,
    MAGIC_WORD,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::{chunks, mutate_bytes, noise};

const VERSIONS: [u32; 3] = [0x0201_0004, 0x0305_0004, 0x0107_0000];

/// Small limits, so that the limit paths are taken often.
fn limits() -> DecoderLimits {
    DecoderLimits {
        max_packet_bytes: 4096,
        max_points: 16,
        max_profile_bins: 64,
        ..DecoderLimits::default()
    }
}

pub(crate) struct TlvTarget {
    limits: DecoderLimits,
    decoder: TlvStreamDecoder,
    stream: Vec<u8>,
}

impl TlvTarget {
    pub(crate) fn new() -> Self {
        Self {
            limits: limits(),
            decoder: TlvStreamDecoder::new(limits()),
            stream: Vec::new(),
        }
    }
}

fn valid_stream(rng: &mut ChaCha8Rng, out: &mut Vec<u8>) {
    for frame_number in 0..rng.random_range(1..6) {
        let points: Vec<DetectedPoint> = (0..rng.random_range(0..30))
            .map(|_| DetectedPoint {
                x_m: rng.random_range(-4.0..4.0),
                y_m: rng.random_range(0.0..6.0),
                velocity_mps: Some(rng.random_range(-2.0..2.0)),
                snr_db: Some(rng.random_range(0.0..40.0)),
                ..DetectedPoint::default()
            })
            .collect();
        let profile: Vec<u16> = (0..rng.random_range(0..200))
            .map(|_| rng.random())
            .collect();
        let version = SdkVersion::from_word(VERSIONS[rng.random_range(0..VERSIONS.len())]);
        let frame = EncodeFrame {
            frame_number,
            points: &points,
            side_info: rng.random(),
            range_profile: rng.random::<bool>().then_some(&profile[..]),
            padding_byte: rng.random(),
            ..EncodeFrame::new(version)
        };
        encode_frame(&frame, out).expect("a valid frame encodes");
    }
}

impl FuzzTarget for TlvTarget {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        self.stream.clear();
        if rng.random_range(0..4) == 0 {
            noise(rng, 2000, &mut self.stream);
        } else {
            valid_stream(rng, &mut self.stream);
            mutate_bytes(rng, &mut self.stream, &MAGIC_WORD, 8);
        }
        let before = self.decoder.stats();
        let mut frame_bytes = 0u64;
        let decoder = &mut self.decoder;
        let max_buffered = self.limits.max_packet_bytes;
        for chunk in chunks(rng, &self.stream, 700) {
            decoder.push(chunk, |frame| {
                frame_bytes += u64::from(frame.header.total_packet_len);
            });
            assert!(
                decoder.buffered_bytes() <= max_buffered,
                "input {input}: the decoder buffers past its limit"
            );
        }
        let after = decoder.finish();
        let skipped = after.skipped_bytes - before.skipped_bytes;
        assert_eq!(
            frame_bytes + skipped,
            self.stream.len() as u64,
            "input {input}: bytes in != bytes in frames + bytes skipped"
        );
        counters.add("frames", after.frames - before.frames);
        counters.add(
            "malformed",
            after.malformed_frames - before.malformed_frames,
        );
        counters.add("skipped_bytes", skipped);
        self.stream.len() as u64
    }
}
