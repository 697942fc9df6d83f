//! Reassembling raw-mode UDP packets into frames.
//!
//! The byte count in each packet says where its payload belongs in the
//! stream, and the stream is frames back to back, so frame `i` is stream
//! bytes `i · frame_bytes ..`. The assembler keeps a small window of
//! consecutive frames open, each with a byte-granular coverage bitmap, so
//! reordering within the window, duplicates and payloads that straddle a
//! frame boundary need no special cases: a frame is complete exactly when
//! every one of its bytes has been covered.

use thiserror::Error;

use super::codec::{decode_frame, DecodeFrameError};
use super::cube::RawCube;
use super::layout::RawFrameLayout;
use super::udp::{parse_packet, PacketError, RawPacket, PACKET_HEADER_BYTES};

/// Frames a [`FrameAssembler`] usually keeps open: enough to absorb the
/// reordering of a switched Ethernet link, at two frames of added latency for
/// a frame that lost a packet.
pub const DEFAULT_FRAME_SLOTS: usize = 3;
/// Most frames a [`FrameAssembler`] may keep open.
pub const MAX_FRAME_SLOTS: usize = 8;

/// A packet more than this many windows before the oldest open frame is
/// implausible (not the stream's); one less far behind is late.
const RESTART_DISTANCE_WINDOWS: u64 = 2;

/// Frames beyond the open window a packet may lie and still be taken as
/// the stream's (the frames between were lost: 25.6 s at 10 frames/s).
pub const MAX_FRAMES_AHEAD: u64 = 256;

/// Implausible packets in a row, each continuing the one before, after
/// which the stream is taken to be at their position (the board restarted,
/// or a gap longer than [`MAX_FRAMES_AHEAD`]); they are then placed.
pub const RESYNC_PACKETS: usize = 3;

/// Largest payload an implausible packet may have and still be held for a
/// re-synchronisation (a UDP datagram's).
const MAX_HELD_PAYLOAD_BYTES: usize = 65_536 - PACKET_HEADER_BYTES;

/// How far (sequence numbers, byte-count steps of its payload) a held
/// packet may lie after the previous one to continue it.
const RESYNC_STEP_PACKETS: u32 = 4;

const BITS_PER_WORD: usize = u64::BITS as usize;

/// Why [`FrameAssembler::new`] refused to build an assembler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum AssemblerCreateError {
    /// The number of open frames is zero or above [`MAX_FRAME_SLOTS`].
    #[error("{slots} frame slots requested, expected 1..={}", MAX_FRAME_SLOTS)]
    FrameSlotsOutOfRange {
        /// The rejected value.
        slots: usize,
    },
}

/// What [`FrameAssembler::push`] did with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketDisposition {
    /// At least one payload byte was new and has been placed.
    Accepted,
    /// Every payload byte had already been received; nothing changed.
    Duplicate,
    /// The payload starts before the oldest open frame; dropped.
    Late,
    /// Its sequence number or byte count is outside the stream's window (a
    /// foreign or garbage datagram, a corrupted header, a restarted board):
    /// dropped, unless the next packets confirm it ([`RESYNC_PACKETS`]).
    Implausible,
}

/// Counters of a [`FrameAssembler`] since its creation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AssemblerStats {
    /// Packets pushed (parsed datagrams, whatever their disposition).
    pub packets_received: u64,
    /// Sequence numbers skipped and not filled by a reordered packet within
    /// the window. A packet dropped as late stays counted here: its data was
    /// not used.
    pub packets_lost: u64,
    /// Packets that brought no new byte.
    pub duplicates: u64,
    /// Packets dropped because they start before the oldest open frame.
    pub late_dropped: u64,
    /// Datagrams [`FrameAssembler::push_datagram`] could not parse.
    pub malformed_datagrams: u64,
    /// Packets whose sequence number or byte count lay outside the stream's
    /// window when they arrived ([`PacketDisposition::Implausible`]); those
    /// that [`RESYNC_PACKETS`] in a row confirmed are placed after all.
    pub implausible_packets: u64,
    /// Frames emitted with every byte received.
    pub frames_complete: u64,
    /// Frames emitted with at least one byte missing.
    pub frames_incomplete: u64,
    /// Frames that received no byte at all before a later frame did; they are
    /// not emitted (a consumer sees the gap in frame indices).
    pub frames_without_data: u64,
    /// Times the stream started over: [`RESYNC_PACKETS`] implausible
    /// packets in a row, continuing one another, lay behind the stream (the
    /// board was restarted). The open frames are finished and frame indices
    /// continue after them.
    pub stream_restarts: u64,
}

/// A frame the assembler finished, lent to the caller's callback.
#[derive(Debug, Clone, Copy)]
pub struct AssembledFrame<'a> {
    index: u64,
    missing_bytes: usize,
    bytes: &'a [u8],
}

impl AssembledFrame<'_> {
    /// Frame number in the stream, from 0 at byte count 0.
    pub fn index(&self) -> u64 {
        self.index
    }

    /// Whether every byte of the frame was received.
    pub fn is_complete(&self) -> bool {
        self.missing_bytes == 0
    }

    /// Bytes of the frame that no packet delivered (they read as zero).
    pub fn missing_bytes(&self) -> usize {
        self.missing_bytes
    }

    /// The frame in `adc_data.bin` format; missing bytes are zero.
    pub fn bytes(&self) -> &[u8] {
        self.bytes
    }

    /// Decodes the frame into `cube`, which must have the assembler's layout.
    pub fn decode_into(&self, cube: &mut RawCube) -> Result<(), DecodeFrameError> {
        decode_frame(self.bytes, cube)
    }
}

/// One open frame: its bytes and which of them have arrived.
#[derive(Debug)]
struct FrameSlot {
    frame_index: Option<u64>,
    bytes: Box<[u8]>,
    coverage: Box<[u64]>,
    received_bytes: usize,
    emitted: bool,
}

impl FrameSlot {
    fn new(frame_bytes: usize) -> Self {
        Self {
            frame_index: None,
            bytes: vec![0; frame_bytes].into_boxed_slice(),
            coverage: vec![0; frame_bytes.div_ceil(BITS_PER_WORD)].into_boxed_slice(),
            received_bytes: 0,
            emitted: false,
        }
    }

    fn holds_data_of(&self, frame_index: u64) -> bool {
        self.frame_index == Some(frame_index) && self.received_bytes > 0
    }

    fn reset(&mut self, frame_index: u64) {
        self.frame_index = Some(frame_index);
        self.bytes.fill(0);
        self.coverage.fill(0);
        self.received_bytes = 0;
        self.emitted = false;
    }

    /// Copies `data` to `offset` and returns how many of its bytes are new.
    fn place(&mut self, offset: usize, data: &[u8]) -> usize {
        self.bytes[offset..offset + data.len()].copy_from_slice(data);
        let new_bytes = mark_covered(&mut self.coverage, offset, offset + data.len());
        self.received_bytes += new_bytes;
        new_bytes
    }

    fn emit(
        &mut self,
        index: u64,
        stats: &mut AssemblerStats,
        on_frame: &mut impl FnMut(AssembledFrame<'_>),
    ) {
        let missing_bytes = self.bytes.len() - self.received_bytes;
        if missing_bytes == 0 {
            stats.frames_complete += 1;
        } else {
            stats.frames_incomplete += 1;
        }
        self.emitted = true;
        on_frame(AssembledFrame {
            index,
            missing_bytes,
            bytes: &self.bytes,
        });
    }
}

/// Sets bits `start..end` of `words` and returns how many were clear.
fn mark_covered(words: &mut [u64], start: usize, end: usize) -> usize {
    let mut newly_set = 0;
    let mut bit = start;
    while bit < end {
        let offset = bit % BITS_PER_WORD;
        let width = (BITS_PER_WORD - offset).min(end - bit);
        let mask = (u64::MAX >> (BITS_PER_WORD - width)) << offset;
        let word = &mut words[bit / BITS_PER_WORD];
        newly_set += (mask & !*word).count_ones() as usize;
        *word |= mask;
        bit += width;
    }
    newly_set
}

/// Reassembles the raw-mode UDP stream into frames, allocation-free after
/// creation.
///
/// Frames `base .. base + slots` are open. A frame is emitted, through the
/// callback of [`FrameAssembler::push`], as soon as it is complete — so
/// frames may be emitted out of order when an older one waits for a packet —
/// or, marked incomplete, when data arrives for a frame beyond the window and
/// the window moves past it. Missing bytes are never hidden: a frame with any
/// hole is reported incomplete with the number of bytes missing.
///
/// The first packet sets the stream's position (frame `i` starts at byte
/// count `i · frame_bytes`; a reader may join a running stream). A packet
/// whose sequence number or byte count no reordering, loss or gap within
/// [`MAX_FRAMES_AHEAD`] explains is implausible and dropped
/// ([`AssemblerStats::implausible_packets`]); [`RESYNC_PACKETS`] of them in
/// a row that continue one another are the stream's new position: behind
/// it, a new stream ([`AssemblerStats::stream_restarts`]: the open frames
/// are finished and the new stream's frames are numbered on after them, so
/// frame indices never go back); ahead of it, a gap whose packets and
/// frames are counted as lost. Sequence numbers wrap at 2³².
#[derive(Debug)]
pub struct FrameAssembler {
    layout: RawFrameLayout,
    frame_bytes: u64,
    slots: Box<[FrameSlot]>,
    base_frame: u64,
    newest_frame_with_data: Option<u64>,
    highest_sequence: u32,
    /// Added to a frame's number in the current stream to give its index:
    /// the frames of the streams before a restart.
    index_offset: u64,
    /// Whether a packet was placed yet (the first one sets the stream's
    /// position: a reader may join a running stream).
    joined: bool,
    /// The lowest index the next emitted frame of a new stream may get:
    /// after every frame emitted so far.
    next_free_index: u64,
    /// Implausible packets held for a re-synchronisation: payloads back to
    /// back, and each one's sequence, byte count and payload length.
    held_bytes: Box<[u8]>,
    held: [(u32, u64, usize); RESYNC_PACKETS],
    held_count: usize,
    stats: AssemblerStats,
}

impl FrameAssembler {
    /// An assembler for frames of `layout` keeping `frame_slots` frames open
    /// (1..=[`MAX_FRAME_SLOTS`], typically [`DEFAULT_FRAME_SLOTS`]); all
    /// memory is reserved here.
    pub fn new(layout: RawFrameLayout, frame_slots: usize) -> Result<Self, AssemblerCreateError> {
        if !(1..=MAX_FRAME_SLOTS).contains(&frame_slots) {
            return Err(AssemblerCreateError::FrameSlotsOutOfRange { slots: frame_slots });
        }
        Ok(Self {
            layout,
            frame_bytes: layout.frame_bytes() as u64,
            slots: (0..frame_slots)
                .map(|_| FrameSlot::new(layout.frame_bytes()))
                .collect(),
            base_frame: 0,
            newest_frame_with_data: None,
            highest_sequence: 0,
            index_offset: 0,
            joined: false,
            next_free_index: 0,
            held_bytes: vec![0; RESYNC_PACKETS * MAX_HELD_PAYLOAD_BYTES].into_boxed_slice(),
            held: [(0, 0, 0); RESYNC_PACKETS],
            held_count: 0,
            stats: AssemblerStats::default(),
        })
    }

    /// Numbers the frames from at least `index` on (a restarted reader
    /// continues after the frames its predecessor published); only before
    /// the first packet.
    pub fn start_indices_at(&mut self, index: u64) {
        if !self.joined {
            self.next_free_index = index;
        }
    }

    /// The layout the assembler was created with.
    pub fn layout(&self) -> RawFrameLayout {
        self.layout
    }

    /// Counters since creation.
    pub fn stats(&self) -> AssemblerStats {
        self.stats
    }

    /// Parses `datagram` and pushes it; a datagram that does not parse is
    /// counted in [`AssemblerStats::malformed_datagrams`] and returned as the
    /// error.
    pub fn push_datagram(
        &mut self,
        datagram: &[u8],
        on_frame: impl FnMut(AssembledFrame<'_>),
    ) -> Result<PacketDisposition, PacketError> {
        match parse_packet(datagram) {
            Ok(packet) => Ok(self.push(&packet, on_frame)),
            Err(error) => {
                self.stats.malformed_datagrams += 1;
                Err(error)
            }
        }
    }

    /// Places one packet's payload and calls `on_frame` for every frame this
    /// finishes (none, one, or several when the window moves).
    ///
    /// The first packet sets the stream's position (a reader that joins a
    /// running stream counts nothing before it as lost; a first frame it
    /// joined in the middle of is skipped). Later packets must be plausible:
    /// a sequence number and a byte count within a window of the stream's
    /// (sequence numbers wrap at 2³²); any other is implausible, and only
    /// [`RESYNC_PACKETS`] of them in a row that continue one another move
    /// the stream there.
    pub fn push(
        &mut self,
        packet: &RawPacket<'_>,
        mut on_frame: impl FnMut(AssembledFrame<'_>),
    ) -> PacketDisposition {
        debug_assert!(packet.byte_count <= super::udp::MAX_BYTE_COUNT);
        self.stats.packets_received += 1;
        if !self.joined {
            self.join(packet, self.next_free_index);
        }
        if !self.is_plausible(packet) {
            self.stats.implausible_packets += 1;
            self.hold(packet, &mut on_frame);
            return PacketDisposition::Implausible;
        }
        self.held_count = 0;
        self.place(packet, true, &mut on_frame)
    }

    /// Takes `packet` as the stream's position: the next sequence number
    /// after it counts losses, the first frame that starts at or after it
    /// is the oldest open one (or, for a stream that has just begun, its
    /// start), and indices go on from at least `first_index`.
    fn join(&mut self, packet: &RawPacket<'_>, first_index: u64) {
        self.joined = true;
        let window = self.slots.len() as u64;
        let packets_per_frame = self
            .frame_bytes
            .div_ceil(packet.payload.len().max(1) as u64);
        if u64::from(packet.sequence) <= window * packets_per_frame
            && packet.byte_count < window * self.frame_bytes
        {
            // The stream has just begun (its first packets may arrive
            // reordered): it is followed from sequence 1, byte count 0.
            self.highest_sequence = 0;
            self.base_frame = 0;
        } else {
            self.highest_sequence = packet.sequence.wrapping_sub(1);
            self.base_frame = packet.byte_count.div_ceil(self.frame_bytes);
        }
        self.index_offset = first_index.saturating_sub(self.base_frame);
        self.newest_frame_with_data = None;
    }

    /// Sequence numbers a packet may lie ahead of (`.0`) or behind (`.1`)
    /// the highest one and still be the stream's.
    fn sequence_window(&self, payload_bytes: usize) -> (u64, u64) {
        let packets_per_frame = self.frame_bytes.div_ceil(payload_bytes.max(1) as u64);
        let window = self.slots.len() as u64;
        (
            (window + MAX_FRAMES_AHEAD) * packets_per_frame,
            (RESTART_DISTANCE_WINDOWS * window + 1) * packets_per_frame,
        )
    }

    /// Whether `packet`'s sequence number and byte count are within the
    /// windows of the stream.
    fn is_plausible(&self, packet: &RawPacket<'_>) -> bool {
        let (ahead, behind) = self.sequence_window(packet.payload.len());
        let forward = u64::from(packet.sequence.wrapping_sub(self.highest_sequence));
        let backward = u64::from(self.highest_sequence.wrapping_sub(packet.sequence));
        let sequence_ok = (1..=ahead).contains(&forward) || backward <= behind;
        let window = self.slots.len() as u64;
        let frame = packet.byte_count / self.frame_bytes;
        let bytes_ok = frame + RESTART_DISTANCE_WINDOWS * window >= self.base_frame
            && frame < self.base_frame + window + MAX_FRAMES_AHEAD;
        sequence_ok && bytes_ok
    }

    /// Holds an implausible packet; once [`RESYNC_PACKETS`] in a row
    /// continue one another, re-synchronises on them and places them.
    fn hold(&mut self, packet: &RawPacket<'_>, on_frame: &mut impl FnMut(AssembledFrame<'_>)) {
        let len = packet.payload.len();
        if len > MAX_HELD_PAYLOAD_BYTES {
            self.held_count = 0;
            return;
        }
        let continues = self.held_count > 0 && {
            let (sequence, byte_count, held_len) = self.held[self.held_count - 1];
            let step = packet.sequence.wrapping_sub(sequence);
            (1..=RESYNC_STEP_PACKETS).contains(&step)
                && packet.byte_count > byte_count
                && packet.byte_count - byte_count
                    <= u64::from(RESYNC_STEP_PACKETS) * held_len.max(1) as u64
        };
        if !continues {
            self.held_count = 0;
        }
        let slot = self.held_count;
        self.held_bytes[slot * MAX_HELD_PAYLOAD_BYTES..][..len].copy_from_slice(packet.payload);
        self.held[slot] = (packet.sequence, packet.byte_count, len);
        self.held_count += 1;
        if self.held_count == RESYNC_PACKETS {
            self.resync(on_frame);
        }
    }

    /// Moves the stream to the held packets and places them: a gap if they
    /// lie ahead (the packets and frames between are lost), a restart of
    /// the stream if they lie behind.
    fn resync(&mut self, on_frame: &mut impl FnMut(AssembledFrame<'_>)) {
        let (sequence, byte_count, _) = self.held[0];
        let ahead = sequence.wrapping_sub(self.highest_sequence) < 1 << 31
            && byte_count / self.frame_bytes >= self.base_frame;
        if ahead {
            self.stats.packets_lost += u64::from(sequence.wrapping_sub(self.highest_sequence)) - 1;
            self.highest_sequence = sequence.wrapping_sub(1);
        } else {
            self.restart_stream(&mut *on_frame);
            let first = RawPacket {
                sequence,
                byte_count,
                payload: &[],
            };
            self.join(&first, self.next_free_index);
        }
        let held_bytes = std::mem::take(&mut self.held_bytes);
        let count = std::mem::replace(&mut self.held_count, 0);
        let held = self.held;
        for (slot, &(sequence, byte_count, len)) in held[..count].iter().enumerate() {
            let packet = RawPacket {
                sequence,
                byte_count,
                payload: &held_bytes[slot * MAX_HELD_PAYLOAD_BYTES..][..len],
            };
            self.place(&packet, false, &mut *on_frame);
        }
        self.held_bytes = held_bytes;
    }

    /// Places a plausible packet; `count` false for a held packet placed on
    /// a re-synchronisation (already counted as implausible).
    fn place(
        &mut self,
        packet: &RawPacket<'_>,
        count: bool,
        on_frame: &mut impl FnMut(AssembledFrame<'_>),
    ) -> PacketDisposition {
        let window = self.slots.len() as u64;
        let forward = packet.sequence.wrapping_sub(self.highest_sequence);
        let arrived_out_of_order = forward == 0 || forward >= 1 << 31;
        if !arrived_out_of_order {
            self.stats.packets_lost += u64::from(forward - 1);
            self.highest_sequence = packet.sequence;
        }
        let base_byte = self.base_frame * self.frame_bytes;
        if packet.byte_count + packet.payload.len() as u64 <= base_byte {
            if count {
                self.stats.late_dropped += 1;
            }
            return PacketDisposition::Late;
        }
        // A payload that began before the oldest open frame (a joined
        // stream's first packet) places only its part in the open frames.
        let skip = base_byte.saturating_sub(packet.byte_count);
        let mut position = packet.byte_count + skip;
        let mut rest = &packet.payload[skip as usize..];
        let mut new_bytes = 0;
        while !rest.is_empty() {
            let frame = position / self.frame_bytes;
            let offset = (position % self.frame_bytes) as usize;
            let (piece, after) = rest.split_at(rest.len().min(self.layout.frame_bytes() - offset));
            if frame >= self.base_frame + window {
                self.advance_to(frame + 1 - window, on_frame);
            }
            let slot = &mut self.slots[(frame % window) as usize];
            if slot.frame_index != Some(frame) {
                slot.reset(frame);
            }
            let placed = slot.place(offset, piece);
            if placed > 0 {
                self.newest_frame_with_data = self.newest_frame_with_data.max(Some(frame));
            }
            if slot.received_bytes == slot.bytes.len() && !slot.emitted {
                let index = self.index_offset + frame;
                slot.emit(index, &mut self.stats, on_frame);
                self.next_free_index = self.next_free_index.max(index + 1);
            }
            new_bytes += placed;
            position += piece.len() as u64;
            rest = after;
        }

        if new_bytes == 0 {
            if count {
                self.stats.duplicates += 1;
            }
            PacketDisposition::Duplicate
        } else {
            if arrived_out_of_order {
                // It fills a gap counted when a later packet overtook it.
                self.stats.packets_lost = self.stats.packets_lost.saturating_sub(1);
            }
            PacketDisposition::Accepted
        }
    }

    /// Finishes every open frame up to the newest one that received data, as
    /// at the end of a stream: frames still missing bytes are emitted as
    /// incomplete. Packets for those frames count as late afterwards.
    pub fn flush(&mut self, mut on_frame: impl FnMut(AssembledFrame<'_>)) {
        if let Some(newest) = self.newest_frame_with_data {
            if newest >= self.base_frame {
                self.advance_to(newest + 1, &mut on_frame);
            }
        }
    }

    /// Finishes the open frames of the old stream and clears the window
    /// (the caller joins the new stream, numbered after the old one's).
    fn restart_stream(&mut self, on_frame: &mut impl FnMut(AssembledFrame<'_>)) {
        self.flush(&mut *on_frame);
        self.stats.stream_restarts += 1;
        self.newest_frame_with_data = None;
        for slot in &mut self.slots {
            slot.frame_index = None;
            slot.received_bytes = 0;
            slot.emitted = false;
        }
    }

    /// Moves the window to start at `new_base`, finishing the frames it leaves.
    fn advance_to(&mut self, new_base: u64, on_frame: &mut impl FnMut(AssembledFrame<'_>)) {
        let window = self.slots.len() as u64;
        let open_end = self.base_frame + window;
        for frame in self.base_frame..new_base.min(open_end) {
            let slot = &mut self.slots[(frame % window) as usize];
            if !slot.holds_data_of(frame) {
                self.stats.frames_without_data += 1;
            } else if !slot.emitted {
                let index = self.index_offset + frame;
                slot.emit(index, &mut self.stats, on_frame);
                self.next_free_index = self.next_free_index.max(index + 1);
            }
        }
        self.stats.frames_without_data += new_base.saturating_sub(open_end);
        self.base_frame = new_base;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_counts_only_newly_set_bits_across_words() {
        let mut words = [0u64; 3];
        assert_eq!(mark_covered(&mut words, 3, 130), 127);
        assert_eq!(mark_covered(&mut words, 0, 192), 65);
        assert_eq!(words, [u64::MAX; 3]);
        assert_eq!(mark_covered(&mut words, 60, 70), 0);
    }

    #[test]
    fn slot_counts_are_validated() {
        let layout = RawFrameLayout::new(4, 1, 1, 1).unwrap();
        assert_eq!(
            FrameAssembler::new(layout, 0).unwrap_err(),
            AssemblerCreateError::FrameSlotsOutOfRange { slots: 0 }
        );
        assert!(FrameAssembler::new(layout, MAX_FRAME_SLOTS + 1).is_err());
        assert!(FrameAssembler::new(layout, DEFAULT_FRAME_SLOTS).is_ok());
    }
}
