//! Fuzzes the UART TLV decoder with random and mutated streams.
//!
//! `cargo run --release -p dimrad-core --example fuzz_tlv_decoder -- [INPUTS] [SEED]`
//! (default one million inputs, seed 1). Each input is pure noise, or valid
//! frames with bytes flipped, inserted, deleted, lengths corrupted and the
//! stream truncated, fed in random chunks. Any panic fails the run; after each
//! input the decoder's accounting must balance: every byte pushed is in a
//! decoded frame, was skipped, or is still buffered.

use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, SdkVersion, TlvStreamDecoder,
    MAGIC_WORD,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const VERSIONS: [u32; 3] = [0x0201_0004, 0x0305_0004, 0x0107_0000];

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
        encode_frame(&frame, out).expect("valid frame");
    }
}

fn mutate(rng: &mut ChaCha8Rng, stream: &mut Vec<u8>) {
    for _ in 0..rng.random_range(0..8) {
        if stream.is_empty() {
            return;
        }
        let at = rng.random_range(0..stream.len());
        match rng.random_range(0..6) {
            0 => stream[at] = rng.random(),
            1 => stream.insert(at, rng.random()),
            2 => {
                stream.remove(at);
            }
            3 => {
                // Corrupt a 32-bit length-like word.
                let end = (at + 4).min(stream.len());
                let word: u32 = rng.random();
                stream[at..end].copy_from_slice(&word.to_le_bytes()[..end - at]);
            }
            4 => {
                stream.splice(at..at, MAGIC_WORD);
            }
            _ => stream.truncate(at),
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let inputs: u64 = args
        .next()
        .map_or(1_000_000, |a| a.parse().expect("INPUTS is a count"));
    let seed: u64 = args
        .next()
        .map_or(1, |a| a.parse().expect("SEED is a number"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let limits = DecoderLimits {
        max_packet_bytes: 4096,
        max_points: 16,
        max_profile_bins: 64,
        ..DecoderLimits::default()
    };
    let mut decoder = TlvStreamDecoder::new(limits);
    let mut stream = Vec::new();
    let mut totals = (0u64, 0u64, 0u64); // bytes, frames, malformed
    for input in 0..inputs {
        stream.clear();
        if rng.random_range(0..4) == 0 {
            stream.extend((0..rng.random_range(0..2000)).map(|_| rng.random::<u8>()));
        } else {
            valid_stream(&mut rng, &mut stream);
            mutate(&mut rng, &mut stream);
        }
        let before = decoder.stats();
        let mut frame_bytes = 0u64;
        let mut rest = &stream[..];
        while !rest.is_empty() {
            let (chunk, later) = rest.split_at(rng.random_range(1..=rest.len().min(700)));
            decoder.push(chunk, |frame| {
                frame_bytes += u64::from(frame.header.total_packet_len);
            });
            assert!(decoder.buffered_bytes() <= limits.max_packet_bytes);
            rest = later;
        }
        let after = decoder.finish();
        let skipped = after.skipped_bytes - before.skipped_bytes;
        assert_eq!(
            frame_bytes + skipped,
            stream.len() as u64,
            "input {input}: bytes unaccounted for"
        );
        totals.0 += stream.len() as u64;
        totals.1 += after.frames - before.frames;
        totals.2 += after.malformed_frames - before.malformed_frames;
        if (input + 1) % 100_000 == 0 {
            eprintln!(
                "{} inputs, {} MB, {} frames decoded, {} malformed",
                input + 1,
                totals.0 / 1_000_000,
                totals.1,
                totals.2
            );
        }
    }
    println!(
        "fuzz_tlv_decoder: {inputs} inputs ({} bytes), {} frames decoded, {} malformed rejected, no panic, accounting balanced",
        totals.0, totals.1, totals.2
    );
}
