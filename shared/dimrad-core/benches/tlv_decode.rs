//! Decode throughput of the UART TLV stream decoder, in MB/s of stream.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, FrameStats, SdkVersion,
    TlvStreamDecoder,
};

/// 500 frames of a typical stair scene: 20 points, a 256-bin range profile,
/// stats, with a few garbage bytes between frames.
fn capture(version: SdkVersion) -> Vec<u8> {
    let points: Vec<DetectedPoint> = (0..20)
        .map(|i| DetectedPoint {
            x_m: 0.05 * i as f32,
            y_m: 1.0 + 0.1 * i as f32,
            velocity_mps: Some(0.0),
            snr_db: Some(15.0),
            noise_db: Some(2.0),
            ..DetectedPoint::default()
        })
        .collect();
    let profile = [1234u16; 256];
    let mut stream = Vec::new();
    for frame_number in 0..500 {
        let frame = EncodeFrame {
            frame_number,
            points: &points,
            side_info: version.major >= 3,
            range_profile: Some(&profile),
            stats: Some(FrameStats::default()),
            ..EncodeFrame::new(version)
        };
        encode_frame(&frame, &mut stream).unwrap();
        stream.extend_from_slice(&[0xee; 3]);
    }
    stream
}

fn decode_throughput(c: &mut Criterion) {
    let mut group = c.benchmark_group("tlv_decode");
    for (name, version) in [("sdk2", 0x0201_0004), ("sdk3", 0x0305_0004)] {
        let stream = capture(SdkVersion::from_word(version));
        group.throughput(Throughput::Bytes(stream.len() as u64));
        for chunk_bytes in [64usize, 4096] {
            let id = BenchmarkId::new(name, format!("{chunk_bytes}B_chunks"));
            let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
            group.bench_function(id, |b| {
                b.iter(|| {
                    let mut points = 0usize;
                    for chunk in stream.chunks(chunk_bytes) {
                        decoder.push(chunk, |frame| points += frame.points.len());
                    }
                    points
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, decode_throughput);
criterion_main!(benches);
