//! The per-frame and per-packet DCA1000 paths allocate nothing after
//! creation, including when they fail and the error is formatted.

use std::io::Write;

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_core::dca1000::{
    decode_frame, encode_frame, packetize, AdcFileReader, AdcFileWriter, FrameAssembler, RawCube,
    RawFrameLayout, RawPacket,
};
use num_complex::Complex;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn layout() -> RawFrameLayout {
    RawFrameLayout::new(64, 4, 2, 4).unwrap()
}

fn filled_cube() -> RawCube {
    let mut cube = RawCube::new(layout());
    for (i, sample) in cube.as_mut_slice().iter_mut().enumerate() {
        *sample = Complex::new(i as i16, -(i as i16));
    }
    cube
}

#[test]
fn codec_and_error_formatting_allocate_nothing() {
    let cube = filled_cube();
    let mut bytes = vec![0; layout().frame_bytes()];
    let mut decoded = RawCube::new(layout());
    let mut message = [0u8; 256];
    let allocations = allocations_during(|| {
        encode_frame(&cube, &mut bytes).unwrap();
        decode_frame(&bytes, &mut decoded).unwrap();
        let error = decode_frame(&bytes[1..], &mut decoded).unwrap_err();
        write!(&mut message[..], "{error}").unwrap();
    });
    assert_eq!(allocations, 0);
    assert_eq!(decoded, cube);
}

#[test]
fn reading_and_writing_frames_allocates_nothing() {
    let cube = filled_cube();
    let frames = 4;
    let mut writer = AdcFileWriter::new(
        Vec::with_capacity(frames * layout().frame_bytes()),
        layout(),
    );
    let allocations = allocations_during(|| {
        for _ in 0..frames {
            writer.write_frame(&cube).unwrap();
        }
    });
    assert_eq!(allocations, 0);

    let recording = writer.into_inner();
    let mut reader = AdcFileReader::new(&recording[..recording.len() - 3], layout(), 0.05);
    let mut read_back = RawCube::new(layout());
    let allocations = allocations_during(|| {
        while reader.next_frame(&mut read_back).unwrap().is_some() {
            assert_eq!(read_back, cube);
        }
    });
    assert_eq!(allocations, 0);
    assert_eq!(reader.frames_read(), frames as u64 - 1);
}

#[test]
fn pushing_packets_and_decoding_emitted_frames_allocates_nothing() {
    let cube = filled_cube();
    let mut stream = vec![0; 6 * layout().frame_bytes()];
    for frame in stream.chunks_exact_mut(layout().frame_bytes()) {
        encode_frame(&cube, frame).unwrap();
    }
    let packets: Vec<RawPacket<'_>> = packetize(&stream, 1456, 1, 0).collect();
    let mut assembler = FrameAssembler::new(layout(), 3).unwrap();
    let mut decoded = RawCube::new(layout());
    let mut datagram = [0u8; 1500];
    let mut complete = 0;
    let allocations = allocations_during(|| {
        for (i, packet) in packets.iter().enumerate() {
            // A lost packet, a duplicate and a garbage datagram on the way.
            if i == 9 {
                continue;
            }
            let bytes = packet.write_datagram(&mut datagram);
            let mut on_frame = |frame: dimrad_core::dca1000::AssembledFrame<'_>| {
                frame.decode_into(&mut decoded).unwrap();
                complete += usize::from(frame.is_complete());
            };
            assembler.push_datagram(bytes, &mut on_frame).unwrap();
            if i == 3 {
                assembler.push_datagram(bytes, &mut on_frame).unwrap();
                assert!(assembler.push_datagram(&bytes[..5], &mut on_frame).is_err());
            }
        }
        assembler.flush(|frame| frame.decode_into(&mut decoded).unwrap());
    });
    assert_eq!(allocations, 0);
    assert_eq!(complete, 5);
    let stats = assembler.stats();
    assert_eq!(
        (
            stats.packets_lost,
            stats.duplicates,
            stats.malformed_datagrams
        ),
        (1, 1, 1)
    );
    assert_eq!(stats.frames_incomplete, 1);
}
