//! DCA1000 raw-mode UDP: a stream of small frames packetized as the board
//! does, then datagrams dropped, duplicated, reordered, truncated,
//! corrupted (sequence numbers, byte counts, payload), the stream restarted
//! from byte count 0, or pure noise; pushed into a fresh assembler with a
//! random window. After each input: datagrams = packets + malformed,
//! packets = accepted + duplicates + late + implausible, emitted frames = complete +
//! incomplete with unique, increasing-by-stream indices and honest missing
//! byte counts; an undamaged stream gives every frame complete and bit-exact.

use std::collections::HashSet;

use dimrad_core::dca1000::{
    packetize, FrameAssembler, PacketDisposition, RawFrameLayout, MAX_FRAME_SLOTS,
    PACKET_HEADER_BYTES,
};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};

pub(crate) struct Dca1000Target {
    layouts: Vec<RawFrameLayout>,
    stream: Vec<u8>,
    datagrams: Vec<Vec<u8>>,
    seen: HashSet<u64>,
}

impl Dca1000Target {
    pub(crate) fn new() -> Self {
        let layouts = [(4, 1, 1, 1), (16, 4, 2, 1), (8, 2, 2, 3), (64, 4, 2, 2)]
            .into_iter()
            .map(|(samples, rx, chirps, loops)| {
                RawFrameLayout::new(samples, rx, chirps, loops).expect("a valid layout")
            })
            .collect();
        Self {
            layouts,
            stream: Vec::new(),
            datagrams: Vec::new(),
            seen: HashSet::new(),
        }
    }
}

fn mutate(rng: &mut ChaCha8Rng, datagrams: &mut Vec<Vec<u8>>) -> usize {
    let count = rng.random_range(0..=6);
    for _ in 0..count {
        if datagrams.is_empty() {
            return count;
        }
        let at = rng.random_range(0..datagrams.len());
        match rng.random_range(0..9) {
            0 => {
                // A burst of losses.
                let end = (at + rng.random_range(1..8)).min(datagrams.len());
                datagrams.drain(at..end);
            }
            1 => {
                let copy = datagrams[at].clone();
                datagrams.insert(rng.random_range(0..=datagrams.len()), copy);
            }
            2 => {
                let end = (at + rng.random_range(2..12)).min(datagrams.len());
                datagrams[at..end].shuffle(rng);
            }
            3 => {
                let len = rng.random_range(0..=datagrams[at].len());
                datagrams[at].truncate(len);
            }
            4 => {
                // Corrupt the sequence number or the byte count.
                let byte = rng.random_range(0..PACKET_HEADER_BYTES.min(datagrams[at].len()).max(1));
                if let Some(b) = datagrams[at].get_mut(byte) {
                    *b = rng.random();
                }
            }
            5 => {
                let datagram = &mut datagrams[at];
                if datagram.len() > PACKET_HEADER_BYTES {
                    let i = rng.random_range(PACKET_HEADER_BYTES..datagram.len());
                    datagram[i] ^= 1 << rng.random_range(0..8);
                }
            }
            6 => {
                // The board restarts: the stream again from the start.
                let again: Vec<Vec<u8>> = datagrams[..at].to_vec();
                datagrams.extend(again);
            }
            7 => {
                let len = rng.random_range(0..64);
                datagrams.insert(at, (0..len).map(|_| rng.random()).collect());
            }
            _ => {
                // A byte count far ahead or far behind.
                if datagrams[at].len() >= PACKET_HEADER_BYTES {
                    let count: u64 = rng.random_range(0..1 << 48);
                    datagrams[at][4..10].copy_from_slice(&count.to_le_bytes()[..6]);
                }
            }
        }
    }
    count
}

impl FuzzTarget for Dca1000Target {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        let layout = self.layouts[rng.random_range(0..self.layouts.len())];
        let frame_bytes = layout.frame_bytes();
        let frames = rng.random_range(1..8);
        self.stream.clear();
        self.stream
            .extend((0..frames * frame_bytes).map(|_| rng.random::<u8>()));
        let payload = rng.random_range(1..=frame_bytes * 2);
        self.datagrams.clear();
        let mut buffer = vec![0u8; PACKET_HEADER_BYTES + payload];
        for packet in packetize(&self.stream, payload, 1, 0) {
            self.datagrams
                .push(packet.write_datagram(&mut buffer).to_vec());
        }
        let intact = if rng.random_range(0..8) == 0 {
            self.datagrams.clear();
            for _ in 0..rng.random_range(0..20) {
                let len = rng.random_range(0..80);
                self.datagrams
                    .push((0..len).map(|_| rng.random()).collect());
            }
            false
        } else {
            mutate(rng, &mut self.datagrams) == 0
        };
        let slots = rng.random_range(1..=MAX_FRAME_SLOTS);
        let mut assembler = FrameAssembler::new(layout, slots).expect("slots in range");
        let (mut accepted, mut duplicates, mut late, mut malformed) = (0u64, 0u64, 0u64, 0u64);
        let mut implausible = 0u64;
        let (mut emitted, mut received_bytes, mut bit_exact) = (0u64, 0u64, true);
        let mut payload_accepted = 0u64;
        self.seen.clear();
        let stream = &self.stream;
        let seen = &mut self.seen;
        let mut on_frame = |frame: dimrad_core::dca1000::AssembledFrame<'_>| {
            emitted += 1;
            assert!(
                seen.insert(frame.index()),
                "input {input}: frame {} emitted twice",
                frame.index()
            );
            assert_eq!(frame.bytes().len(), frame_bytes, "input {input}");
            assert!(frame.missing_bytes() <= frame_bytes, "input {input}");
            assert_eq!(frame.is_complete(), frame.missing_bytes() == 0);
            received_bytes += (frame_bytes - frame.missing_bytes()) as u64;
            let index = frame.index() as usize;
            let start = index.saturating_mul(frame_bytes);
            bit_exact &= stream.get(start..start + frame_bytes) == Some(frame.bytes());
        };
        let mut bytes = 0;
        for datagram in &self.datagrams {
            bytes += datagram.len() as u64;
            match assembler.push_datagram(datagram, &mut on_frame) {
                Ok(PacketDisposition::Accepted) => {
                    accepted += 1;
                    payload_accepted += (datagram.len() - PACKET_HEADER_BYTES) as u64;
                }
                Ok(PacketDisposition::Duplicate) => duplicates += 1,
                Ok(PacketDisposition::Late) => late += 1,
                Ok(PacketDisposition::Implausible) => {
                    // Placed after all if the next ones confirm it.
                    implausible += 1;
                    payload_accepted += (datagram.len() - PACKET_HEADER_BYTES) as u64;
                }
                Err(_) => malformed += 1,
            }
        }
        assembler.flush(&mut on_frame);
        let stats = assembler.stats();
        assert_eq!(
            self.datagrams.len() as u64,
            stats.packets_received + stats.malformed_datagrams,
            "input {input}: datagrams != packets + malformed ({stats:?})"
        );
        assert_eq!(
            (
                accepted + duplicates + late + implausible,
                duplicates,
                late,
                implausible,
                malformed
            ),
            (
                stats.packets_received,
                stats.duplicates,
                stats.late_dropped,
                stats.implausible_packets,
                stats.malformed_datagrams
            ),
            "input {input}: packet dispositions do not match the counters ({stats:?})"
        );
        assert_eq!(
            emitted,
            stats.frames_complete + stats.frames_incomplete,
            "input {input}: frames emitted != complete + incomplete ({stats:?})"
        );
        assert!(
            received_bytes <= payload_accepted,
            "input {input}: frames hold {received_bytes} bytes, packets brought {payload_accepted}"
        );
        if intact {
            assert_eq!(
                (
                    stats.frames_complete,
                    stats.frames_incomplete,
                    stats.packets_lost
                ),
                (frames as u64, 0, 0),
                "input {input}: an intact stream ({stats:?})"
            );
            assert!(bit_exact, "input {input}: an intact stream's frames differ");
        }
        counters.add("datagrams", self.datagrams.len() as u64);
        counters.add("accepted", accepted);
        counters.add("duplicates", duplicates);
        counters.add("late", late);
        counters.add("implausible", implausible);
        counters.add("malformed", malformed);
        counters.add("lost", stats.packets_lost);
        counters.add("frames_complete", stats.frames_complete);
        counters.add("frames_incomplete", stats.frames_incomplete);
        counters.add("stream_restarts", stats.stream_restarts);
        bytes
    }
}
