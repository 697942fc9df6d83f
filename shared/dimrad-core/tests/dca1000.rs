//! The DCA1000 codecs through their public API: file round trips, the
//! byte-level lane order, and UDP reassembly under loss, reordering and
//! duplication.

use std::io::{self, Read};

use dimrad_core::dca1000::{
    decode_frame, encode_frame, packetize, parse_packet, AdcFileReader, AdcFileWriter,
    AdcReadError, AssembledFrame, AssemblerStats, FrameAssembler, PacketDisposition, RawCube,
    RawFrameLayout, RawPacket, PACKET_HEADER_BYTES,
};
use num_complex::Complex;
use proptest::prelude::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FRAME_PERIOD_S: f64 = 0.1;

fn random_cube(layout: RawFrameLayout, rng: &mut ChaCha8Rng) -> RawCube {
    let mut cube = RawCube::new(layout);
    for sample in cube.as_mut_slice() {
        *sample = Complex::new(rng.random(), rng.random());
    }
    cube
}

fn recording(layout: RawFrameLayout, frames: usize, seed: u64) -> (Vec<RawCube>, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cubes: Vec<_> = (0..frames).map(|_| random_cube(layout, &mut rng)).collect();
    let mut writer = AdcFileWriter::new(Vec::new(), layout);
    for cube in &cubes {
        writer.write_frame(cube).unwrap();
    }
    (cubes, writer.into_inner())
}

/// Hands out at most `chunk` bytes per read and fails every other read with
/// `Interrupted`, as a slow pipe or a signal would.
struct ChoppyReader<'a> {
    bytes: &'a [u8],
    chunk: usize,
    interrupt_next: bool,
}

impl Read for ChoppyReader<'_> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        self.interrupt_next = !self.interrupt_next;
        if self.interrupt_next {
            return Err(io::ErrorKind::Interrupted.into());
        }
        let n = self.chunk.min(out.len()).min(self.bytes.len());
        out[..n].copy_from_slice(&self.bytes[..n]);
        self.bytes = &self.bytes[n..];
        Ok(n)
    }
}

fn layouts() -> impl Strategy<Value = RawFrameLayout> {
    (1usize..=8, 1usize..=4, 1usize..=3, 1usize..=4)
        .prop_map(|(pairs, rx, tx, loops)| RawFrameLayout::new(2 * pairs, rx, tx, loops).unwrap())
}

proptest! {
    #[test]
    fn frames_written_read_back_equal_and_a_truncated_tail_is_reported(
        layout in layouts(),
        frames in 0usize..5,
        tail_fraction in 0.0f64..1.0,
        chunk in 1usize..200,
        seed in any::<u64>(),
    ) {
        let (cubes, mut bytes) = recording(layout, frames + 1, seed);
        // Keep `frames` whole frames and a partial one (possibly empty).
        let tail_bytes = (tail_fraction * layout.frame_bytes() as f64) as usize;
        bytes.truncate(frames * layout.frame_bytes() + tail_bytes);

        let source = ChoppyReader { bytes: &bytes, chunk, interrupt_next: false };
        let mut reader = AdcFileReader::new(source, layout, FRAME_PERIOD_S);
        let mut cube = RawCube::new(layout);
        for (index, expected) in cubes[..frames].iter().enumerate() {
            let info = reader.next_frame(&mut cube).unwrap().unwrap();
            prop_assert_eq!(info.index, index as u64);
            prop_assert_eq!(info.t_s, index as f64 * FRAME_PERIOD_S);
            prop_assert_eq!(&cube, expected);
        }
        prop_assert!(reader.next_frame(&mut cube).unwrap().is_none());
        prop_assert!(reader.next_frame(&mut cube).unwrap().is_none());
        prop_assert_eq!(reader.trailing_partial_bytes(), tail_bytes);
        prop_assert_eq!(reader.frames_read(), frames as u64);
    }

    #[test]
    fn encode_then_decode_is_the_identity(layout in layouts(), seed in any::<u64>()) {
        let cube = random_cube(layout, &mut ChaCha8Rng::seed_from_u64(seed));
        let mut bytes = vec![0; layout.frame_bytes()];
        encode_frame(&cube, &mut bytes).unwrap();
        let mut decoded = RawCube::new(layout);
        decode_frame(&bytes, &mut decoded).unwrap();
        prop_assert_eq!(decoded, cube);
    }

    #[test]
    fn garbage_datagrams_never_panic(datagrams in prop::collection::vec(
        prop::collection::vec(any::<u8>(), 0..40), 1..20)
    ) {
        let layout = RawFrameLayout::new(2, 1, 1, 1).unwrap();
        let mut assembler = FrameAssembler::new(layout, 2).unwrap();
        let mut malformed = 0;
        for datagram in &datagrams {
            let parsed = parse_packet(datagram);
            let pushed = assembler.push_datagram(datagram, |frame| {
                assert!(frame.missing_bytes() <= layout.frame_bytes());
            });
            prop_assert_eq!(parsed.is_err(), pushed.is_err());
            malformed += u64::from(parsed.is_err());
        }
        assembler.flush(|_| {});
        prop_assert_eq!(assembler.stats().malformed_datagrams, malformed);
    }
}

#[test]
fn lanes_carry_i_n_i_n1_q_n_q_n1_per_receiver_and_chirp() {
    // 4 samples, 2 RX, 1 TX, 2 loops: 2 chirps of 2 receivers.
    let layout = RawFrameLayout::new(4, 2, 1, 2).unwrap();
    let mut cube = RawCube::new(layout);
    for chirp in 0..2 {
        for rx in 0..2 {
            for n in 0..4 {
                let base = (100 * chirp + 10 * rx + n) as i16;
                *cube.sample_mut(chirp, rx, n) = Complex::new(base, -base - 1);
            }
        }
    }
    let mut bytes = vec![0; layout.frame_bytes()];
    encode_frame(&cube, &mut bytes).unwrap();

    let le = |values: &[i16]| -> Vec<u8> { values.iter().flat_map(|v| v.to_le_bytes()).collect() };
    let mut expected = Vec::new();
    // Chirp 0, RX0: samples (0, -1), (1, -2), (2, -3), (3, -4).
    expected.extend(le(&[0, 1, -1, -2, 2, 3, -3, -4]));
    // Chirp 0, RX1: (10, -11) ... (13, -14).
    expected.extend(le(&[10, 11, -11, -12, 12, 13, -13, -14]));
    // Chirp 1, RX0 and RX1.
    expected.extend(le(&[100, 101, -101, -102, 102, 103, -103, -104]));
    expected.extend(le(&[110, 111, -111, -112, 112, 113, -113, -114]));
    assert_eq!(bytes, expected);
    // Spot-check the raw bytes of the first group: I(0)=0, I(1)=1, Q(0)=-1, Q(1)=-2.
    assert_eq!(bytes[..8], [0x00, 0x00, 0x01, 0x00, 0xff, 0xff, 0xfe, 0xff]);

    let mut decoded = RawCube::new(layout);
    decode_frame(&bytes, &mut decoded).unwrap();
    assert_eq!(decoded, cube);
}

#[test]
fn wrong_lengths_and_layouts_are_errors_that_say_what_was_expected() {
    let layout = RawFrameLayout::new(144, 4, 2, 8).unwrap();
    let mut cube = RawCube::new(layout);
    let error = decode_frame(&vec![0; 36_863], &mut cube).unwrap_err();
    assert_eq!(
        error.to_string(),
        "frame is 36863 bytes, expected 36864 for 144 samples × 4 RX × 16 chirps"
    );
    let error = encode_frame(&cube, &mut vec![0; 36_865]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "output buffer is 36865 bytes, expected 36864 for 144 samples × 4 RX × 16 chirps"
    );

    let other = RawFrameLayout::new(144, 4, 2, 4).unwrap();
    let mut reader = AdcFileReader::new(&[][..], other, FRAME_PERIOD_S);
    let error = reader.next_frame(&mut cube).unwrap_err();
    assert!(matches!(error, AdcReadError::LayoutMismatch { .. }));
    assert_eq!(
        error.to_string(),
        "cube holds 144 samples × 4 RX × 16 chirps, expected 144 samples × 4 RX × 8 chirps \
         as the reader was created for"
    );
    assert!(AdcFileWriter::new(Vec::new(), other)
        .write_frame(&cube)
        .is_err());
}

#[test]
fn a_read_error_other_than_interrupted_is_returned_and_reading_resumes() {
    struct FailOnce<'a> {
        bytes: &'a [u8],
        failed: bool,
    }
    impl Read for FailOnce<'_> {
        fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
            if !self.failed && !self.bytes.len().is_multiple_of(2) {
                self.failed = true;
                return Err(io::ErrorKind::TimedOut.into());
            }
            let n = out.len().min(self.bytes.len()).min(5);
            out[..n].copy_from_slice(&self.bytes[..n]);
            self.bytes = &self.bytes[n..];
            Ok(n)
        }
    }
    let layout = RawFrameLayout::new(4, 2, 1, 1).unwrap();
    let (cubes, bytes) = recording(layout, 2, 7);
    let mut reader = AdcFileReader::new(
        FailOnce {
            bytes: &bytes,
            failed: false,
        },
        layout,
        1.0,
    );
    let mut cube = RawCube::new(layout);
    let mut read = Vec::new();
    loop {
        match reader.next_frame(&mut cube) {
            Ok(Some(_)) => read.push(cube.clone()),
            Ok(None) => break,
            Err(AdcReadError::Io(error)) => assert_eq!(error.kind(), io::ErrorKind::TimedOut),
            Err(error) => panic!("{error}"),
        }
    }
    assert_eq!(read, cubes);
}

// ---- UDP reassembly ----

/// 64 samples, 4 RX, 2 TX, 4 loops: 8192-byte frames.
fn udp_layout() -> RawFrameLayout {
    RawFrameLayout::new(64, 4, 2, 4).unwrap()
}

const DCA_PAYLOAD_BYTES: usize = 1456;

#[derive(Debug, PartialEq)]
struct Emitted {
    index: u64,
    missing_bytes: usize,
    bytes: Vec<u8>,
}

fn assemble<'a>(
    layout: RawFrameLayout,
    slots: usize,
    packets: impl IntoIterator<Item = RawPacket<'a>>,
) -> (Vec<Emitted>, AssemblerStats) {
    let mut assembler = FrameAssembler::new(layout, slots).unwrap();
    let mut emitted = Vec::new();
    let mut collect = |frame: AssembledFrame<'_>| {
        assert_eq!(frame.is_complete(), frame.missing_bytes() == 0);
        emitted.push(Emitted {
            index: frame.index(),
            missing_bytes: frame.missing_bytes(),
            bytes: frame.bytes().to_vec(),
        });
    };
    for packet in packets {
        assembler.push(&packet, &mut collect);
    }
    assembler.flush(&mut collect);
    emitted.sort_by_key(|frame| frame.index);
    (emitted, assembler.stats())
}

fn frame_of(stream: &[u8], layout: RawFrameLayout, index: usize) -> &[u8] {
    &stream[index * layout.frame_bytes()..(index + 1) * layout.frame_bytes()]
}

#[test]
fn an_in_order_stream_gives_every_frame_complete_and_bit_exact() {
    let layout = udp_layout();
    let (cubes, stream) = recording(layout, 6, 1);
    // Serialise each packet and parse it back, as the socket path does.
    let mut assembler = FrameAssembler::new(layout, 3).unwrap();
    let mut cube = RawCube::new(layout);
    let mut next_index = 0;
    let mut datagram = [0; 2048];
    for packet in packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0) {
        let disposition = assembler
            .push_datagram(packet.write_datagram(&mut datagram), |frame| {
                assert_eq!(frame.index(), next_index);
                assert!(frame.is_complete());
                frame.decode_into(&mut cube).unwrap();
                assert_eq!(cube, cubes[next_index as usize]);
                next_index += 1;
            })
            .unwrap();
        assert_eq!(disposition, PacketDisposition::Accepted);
    }
    // Complete frames are emitted at once, not at flush.
    assert_eq!(next_index, 6);
    let stats = assembler.stats();
    assert_eq!(
        stats.packets_received,
        stream.len().div_ceil(DCA_PAYLOAD_BYTES) as u64
    );
    assert_eq!(
        (
            stats.packets_lost,
            stats.duplicates,
            stats.late_dropped,
            stats.frames_complete
        ),
        (0, 0, 0, 6)
    );
    assert_eq!((stats.frames_incomplete, stats.frames_without_data), (0, 0));
}

#[test]
fn packets_shuffled_within_the_window_still_give_complete_frames() {
    let layout = udp_layout();
    let slots = 3;
    let (_, stream) = recording(layout, 10, 2);
    let mut packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    // Blocks of (slots - 1) frames' bytes span at most `slots` frames, so
    // shuffling within a block never outruns the window.
    let block = (slots - 1) * layout.frame_bytes() / DCA_PAYLOAD_BYTES;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for chunk in packets.chunks_mut(block) {
        chunk.shuffle(&mut rng);
    }
    let (emitted, stats) = assemble(layout, slots, packets);
    assert_eq!(emitted.len(), 10);
    for (index, frame) in emitted.iter().enumerate() {
        assert_eq!(frame.index, index as u64);
        assert_eq!(frame.missing_bytes, 0);
        assert_eq!(frame.bytes, frame_of(&stream, layout, index));
    }
    assert_eq!(
        (stats.packets_lost, stats.duplicates, stats.late_dropped),
        (0, 0, 0)
    );
}

#[test]
fn a_dropped_packet_makes_only_its_frame_incomplete_by_its_payload_size() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 5, 4);
    // Packet 6 covers stream bytes 8736..10192, inside frame 1 (8192..16384).
    let packets = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0)
        .enumerate()
        .filter(|&(i, _)| i != 6)
        .map(|(_, packet)| packet);
    let (emitted, stats) = assemble(layout, 3, packets);
    let missing: Vec<_> = emitted.iter().map(|f| (f.index, f.missing_bytes)).collect();
    assert_eq!(
        missing,
        [(0, 0), (1, DCA_PAYLOAD_BYTES), (2, 0), (3, 0), (4, 0)]
    );
    // The hole is zero, never stale data; every other byte is exact.
    let mut expected = frame_of(&stream, layout, 1).to_vec();
    expected[8736 - 8192..10192 - 8192].fill(0);
    assert_eq!(emitted[1].bytes, expected);
    assert_eq!(stats.packets_lost, 1);
    assert_eq!((stats.frames_complete, stats.frames_incomplete), (4, 1));
}

#[test]
fn a_dropped_packet_straddling_a_boundary_is_missed_by_both_frames() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 3, 5);
    // Packet 5 covers 7280..8736: 912 bytes of frame 0 and 544 of frame 1.
    let packets = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0)
        .enumerate()
        .filter(|&(i, _)| i != 5)
        .map(|(_, packet)| packet);
    let (emitted, _) = assemble(layout, 2, packets);
    let missing: Vec<_> = emitted.iter().map(|f| (f.index, f.missing_bytes)).collect();
    assert_eq!(missing, [(0, 912), (1, 544), (2, 0)]);
}

#[test]
fn duplicated_packets_are_counted_once_and_change_nothing() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 4, 6);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    let mut with_duplicates = Vec::new();
    for (i, packet) in packets.iter().enumerate() {
        with_duplicates.push(*packet);
        if i % 3 == 0 {
            with_duplicates.push(*packet);
        }
    }
    // A duplicate arriving later, while its frame is still in the window.
    with_duplicates.insert(with_duplicates.len() - 4, packets[packets.len() - 8]);
    let duplicates = with_duplicates.len() - packets.len();

    let (emitted, stats) = assemble(layout, 3, with_duplicates);
    assert_eq!(emitted.len(), 4);
    for (index, frame) in emitted.iter().enumerate() {
        assert_eq!(frame.missing_bytes, 0);
        assert_eq!(frame.bytes, frame_of(&stream, layout, index));
    }
    assert_eq!(stats.duplicates, duplicates as u64);
    assert_eq!((stats.packets_lost, stats.frames_complete), (0, 4));
}

#[test]
fn a_packet_behind_the_oldest_open_frame_is_dropped_as_late() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 5, 8);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let mut emitted = 0;
    for packet in &packets {
        assembler.push(packet, |_| emitted += 1);
    }
    assert_eq!(
        assembler.push(&packets[0], |_| emitted += 1),
        PacketDisposition::Late
    );
    assert_eq!(emitted, 5);
    assert_eq!(assembler.stats().late_dropped, 1);
    assert_eq!(assembler.stats().duplicates, 0);
}

#[test]
fn a_reordered_packet_fills_its_sequence_gap() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 2, 9);
    let mut packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    packets.swap(3, 4);
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    for (i, packet) in packets.iter().enumerate() {
        assembler.push(packet, |_| {});
        let expected_lost = u64::from(i == 3);
        assert_eq!(
            assembler.stats().packets_lost,
            expected_lost,
            "after packet {i}"
        );
    }
}

#[test]
fn a_frame_that_received_nothing_is_counted_not_emitted() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 5, 10);
    // 1024-byte payloads: 8 per frame; drop all of frame 2.
    let packets = packetize(&stream, 1024, 1, 0)
        .enumerate()
        .filter(|&(i, _)| !(16..24).contains(&i))
        .map(|(_, packet)| packet);
    let (emitted, stats) = assemble(layout, 2, packets);
    let indices: Vec<_> = emitted.iter().map(|f| (f.index, f.missing_bytes)).collect();
    assert_eq!(indices, [(0, 0), (1, 0), (3, 0), (4, 0)]);
    assert_eq!((stats.packets_lost, stats.frames_without_data), (8, 1));
}

#[test]
fn a_jump_past_the_window_flushes_open_frames_as_incomplete() {
    let layout = RawFrameLayout::new(2, 1, 1, 1).unwrap(); // 8-byte frames
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let mut emitted = Vec::new();
    let half = [1u8; 4];
    let packet = |sequence, byte_count| RawPacket {
        sequence,
        byte_count,
        payload: &half,
    };
    assembler.push(&packet(1, 0), |f| {
        emitted.push((f.index(), f.missing_bytes()))
    });
    assembler.push(&packet(2, 12), |f| {
        emitted.push((f.index(), f.missing_bytes()))
    });
    assert!(emitted.is_empty());
    // Frame 100: frames 0 and 1 leave the window, 2..=98 never had data.
    assembler.push(&packet(3, 800), |f| {
        emitted.push((f.index(), f.missing_bytes()))
    });
    assert_eq!(emitted, [(0, 4), (1, 4)]);
    assert_eq!(assembler.stats().frames_without_data, 97);
    assert_eq!(assembler.stats().frames_incomplete, 2);
}

#[test]
fn payloads_larger_than_a_frame_fill_several_frames() {
    let layout = RawFrameLayout::new(2, 1, 1, 1).unwrap(); // 8-byte frames
    let (_, stream) = recording(layout, 7, 11);
    let (emitted, stats) = assemble(layout, 2, packetize(&stream, 20, 1, 0));
    assert_eq!(emitted.len(), 7);
    for (index, frame) in emitted.iter().enumerate() {
        assert_eq!((frame.index, frame.missing_bytes), (index as u64, 0));
        assert_eq!(frame.bytes, frame_of(&stream, layout, index));
    }
    assert_eq!(stats.frames_complete, 7);
}

#[test]
fn a_restarted_stream_is_followed_with_indices_continuing() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 10, 12);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let mut emitted = Vec::new();
    // The board sends 10 frames, is restarted, and sends the same 10 frames
    // again from byte count 0 and sequence number 1.
    for packet in packets.iter().chain(&packets) {
        assembler.push(packet, |frame| {
            emitted.push((frame.index(), frame.missing_bytes(), frame.bytes().to_vec()));
        });
    }
    assembler.flush(|frame| {
        emitted.push((frame.index(), frame.missing_bytes(), frame.bytes().to_vec()));
    });
    let indices: Vec<u64> = emitted.iter().map(|frame| frame.0).collect();
    assert_eq!(indices, (0..20).collect::<Vec<_>>());
    for (index, missing, bytes) in &emitted {
        assert_eq!(*missing, 0, "frame {index}");
        assert_eq!(bytes, frame_of(&stream, layout, *index as usize % 10));
    }
    let stats = assembler.stats();
    assert_eq!(stats.stream_restarts, 1);
    assert_eq!((stats.late_dropped, stats.packets_lost), (0, 0));
    assert_eq!(stats.frames_complete, 20);
}

#[test]
fn a_corrupt_byte_count_far_ahead_does_not_stop_the_stream() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 12, 13);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let mut complete_after_corruption = 0;
    let (mut before, mut after) = (Vec::new(), Vec::new());
    let corrupt_at = packets.len() / 3;
    for (i, packet) in packets.iter().enumerate() {
        let mut packet = *packet;
        if i == corrupt_at {
            packet.byte_count = 1 << 40;
        }
        assembler.push(&packet, |frame| {
            if i < corrupt_at {
                before.push(frame.index());
            } else if i > corrupt_at {
                after.push(frame.index());
                if frame.is_complete() {
                    complete_after_corruption += 1;
                }
            }
        });
    }
    // Indices never go back to those of the stream before the corruption.
    let newest_before = before.iter().max().unwrap();
    assert!(
        after.iter().all(|index| index > newest_before),
        "{before:?} {after:?}"
    );
    // One implausible packet is dropped; the stream is not moved.
    assert_eq!(assembler.stats().stream_restarts, 0);
    assert_eq!(assembler.stats().implausible_packets, 1);
    assert!(
        complete_after_corruption >= 6,
        "{complete_after_corruption} complete frames after the corrupt packet"
    );
}

/// Pushes `packets`, then flushes; the emitted frames' indices and missing
/// bytes, and the counters.
fn indices_of(
    assembler: &mut FrameAssembler,
    datagrams: impl IntoIterator<Item = Vec<u8>>,
) -> Vec<(u64, usize)> {
    let mut emitted = Vec::new();
    for datagram in datagrams {
        let _ = assembler.push_datagram(&datagram, |frame| {
            emitted.push((frame.index(), frame.missing_bytes()))
        });
    }
    assembler.flush(|frame| emitted.push((frame.index(), frame.missing_bytes())));
    emitted
}

fn datagram(packet: &RawPacket<'_>) -> Vec<u8> {
    let mut buf = vec![0u8; PACKET_HEADER_BYTES + packet.payload.len()];
    packet.write_datagram(&mut buf).to_vec()
}

#[test]
fn garbage_and_foreign_datagrams_neither_move_the_index_nor_hide_later_losses() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 8, 21);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    let payload = [7u8; 64];
    let mut datagrams: Vec<Vec<u8>> = Vec::new();
    for (i, packet) in packets.iter().enumerate() {
        match i {
            // 64 bytes of 0xFF (byte count 2⁴⁸ − 1).
            10 => datagrams.push(vec![0xff; 64]),
            // A plausible-looking datagram with sequence 0x7FFFFFFF.
            20 => datagrams.push(datagram(&RawPacket {
                sequence: 0x7fff_ffff,
                byte_count: packet.byte_count,
                payload: &payload,
            })),
            // A byte count of 2⁴⁷.
            30 => datagrams.push(datagram(&RawPacket {
                sequence: packet.sequence,
                byte_count: 1 << 47,
                payload: &payload,
            })),
            _ => {}
        }
        // One genuine packet lost after the garbage.
        if i != 40 {
            datagrams.push(datagram(packet));
        }
    }
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let emitted = indices_of(&mut assembler, datagrams);
    let indices: Vec<u64> = emitted.iter().map(|&(index, _)| index).collect();
    assert_eq!(indices, (0..8).collect::<Vec<_>>(), "{emitted:?}");
    assert_eq!(
        emitted.iter().filter(|(_, missing)| *missing > 0).count(),
        1
    );
    let stats = assembler.stats();
    assert_eq!(stats.implausible_packets, 3, "{stats:?}");
    assert_eq!(stats.packets_lost, 1, "{stats:?}");
    assert_eq!(stats.stream_restarts, 0, "{stats:?}");
}

#[test]
fn a_reader_joining_a_running_stream_counts_nothing_before_it_as_lost() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 10, 22);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).collect();
    // The reader starts while the board sends frame 4, mid-frame.
    let joined_at = packets
        .iter()
        .position(|p| p.byte_count > 4 * layout.frame_bytes() as u64 + 100)
        .unwrap();
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    let emitted = indices_of(&mut assembler, packets[joined_at..].iter().map(datagram));
    assert_eq!(emitted, [(5, 0), (6, 0), (7, 0), (8, 0), (9, 0)]);
    let stats = assembler.stats();
    assert_eq!((stats.packets_lost, stats.frames_without_data), (0, 0));
}

#[test]
fn the_sequence_number_wrap_loses_no_packet_and_no_frame() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 6, 23);
    let packets: Vec<_> = packetize(&stream, DCA_PAYLOAD_BYTES, u32::MAX - 10, 0).collect();
    assert!(packets.iter().any(|p| p.sequence == 0));
    let (emitted, stats) = assemble(layout, 2, packets);
    assert_eq!(emitted.len(), 6);
    assert!(emitted.iter().all(|frame| frame.missing_bytes == 0));
    assert_eq!((stats.packets_lost, stats.implausible_packets), (0, 0));
}

#[test]
fn a_restarted_reader_numbers_the_frames_after_its_predecessors() {
    let layout = udp_layout();
    let (_, stream) = recording(layout, 4, 24);
    let mut assembler = FrameAssembler::new(layout, 2).unwrap();
    assembler.start_indices_at(100);
    let emitted = indices_of(
        &mut assembler,
        packetize(&stream, DCA_PAYLOAD_BYTES, 1, 0).map(|p| datagram(&p)),
    );
    assert_eq!(emitted, [(100, 0), (101, 0), (102, 0), (103, 0)]);
}
