//! The TLV decoder allocates nothing after construction.

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_core::tlv::{
    encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, FrameStats, SdkVersion,
    TlvStreamDecoder,
};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn decoding_a_long_stream_allocates_nothing() {
    let mut stream = vec![0x5a; 13];
    for (frame_number, version) in (0..200).zip([0x0201_0004u32, 0x0305_0004].iter().cycle()) {
        let points = [DetectedPoint {
            x_m: 0.5,
            y_m: 1.5,
            velocity_mps: Some(0.0),
            snr_db: Some(20.0),
            noise_db: Some(3.0),
            ..DetectedPoint::default()
        }; 12];
        let frame = EncodeFrame {
            frame_number,
            points: &points,
            side_info: *version >= 0x0300_0000,
            range_profile: Some(&[100; 256]),
            noise_profile: Some(&[50; 256]),
            stats: Some(FrameStats::default()),
            ..EncodeFrame::new(SdkVersion::from_word(*version))
        };
        encode_frame(&frame, &mut stream).unwrap();
        stream.extend_from_slice(&[1, 2, 3]); // garbage between frames
    }
    stream.truncate(stream.len() - 100); // ends mid-frame

    let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
    let mut frames = 0;
    let mut points = 0;
    let allocations = allocations_during(|| {
        for chunk in stream.chunks(97) {
            decoder.push(chunk, |frame| {
                frames += 1;
                points += frame.points.len();
            });
        }
        decoder.finish();
    });
    assert_eq!(allocations, 0);
    assert_eq!(frames, 199);
    assert_eq!(points, 199 * 12);
}
