//! The streaming, resynchronising UART frame decoder.

use std::fmt;

use super::le::LeCursor;
use super::types::{
    DetectedPoint, FrameHeader, FrameStats, HeaderFormat, PointLayout, SdkVersion,
    TemperatureStats, UartFrame, TEMPERATURE_SENSORS,
};
use super::{tlv_type, MAGIC_WORD, TLV_HEADER_BYTES};

/// Bytes of the header needed to read `platform` and so choose the header
/// variant (magic, version, totalPacketLen, platform).
const HEADER_PREFIX_BYTES: usize = 20;

/// Sizes the decoder reserves at construction; nothing grows afterwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecoderLimits {
    /// The longest packet accepted (header, TLVs and padding); longer ones are
    /// rejected as malformed. This is also all the decoder ever buffers.
    pub max_packet_bytes: usize,
    /// Points kept per frame; more are counted in `points_dropped`.
    pub max_points: usize,
    /// Range/noise profile bins kept per frame; more are counted.
    pub max_profile_bins: usize,
    /// TLV types listed per frame; more are counted.
    pub max_tlvs: usize,
    /// The header variant, or `None` to choose it from each frame's
    /// `platform` word.
    pub header_format: Option<HeaderFormat>,
}

impl Default for DecoderLimits {
    /// 64 KiB packets (the largest heat maps of a 256-bin profile fit), 512
    /// points, 1024 profile bins, 32 TLVs, header variant from the platform.
    fn default() -> Self {
        Self {
            max_packet_bytes: 64 * 1024,
            max_points: 512,
            max_profile_bins: 1024,
            max_tlvs: 32,
            header_format: None,
        }
    }
}

/// Why a frame that began with the magic word was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MalformedReason {
    /// `totalPacketLen` is shorter than the header or longer than
    /// [`DecoderLimits::max_packet_bytes`].
    ImpossiblePacketLength {
        /// The header's `totalPacketLen`.
        total_packet_len: u32,
    },
    /// `numTLVs` TLV headers cannot fit in the packet.
    TooManyTlvs {
        /// The header's `numTLVs`.
        num_tlvs: u32,
    },
    /// A TLV's length runs past the end of the packet.
    TlvOverrun {
        /// The TLV's type.
        tlv_type: u32,
        /// Its declared payload length.
        length: u32,
    },
    /// A known TLV's payload does not have the length its type requires.
    BadTlvLength {
        /// The TLV's type.
        tlv_type: u32,
        /// Its declared payload length.
        length: u32,
    },
    /// A new magic word starts inside the packet: the frame was cut short
    /// (the device restarted, or bytes were lost) and the next frame begins.
    CutShort {
        /// Offset of the new magic word from the start of the rejected frame.
        next_magic_at: usize,
    },
    /// The Q-format of SDK 2.x points is larger than 15 bits.
    BadQFormat {
        /// The descriptor's xyzQFormat.
        q_format: u16,
    },
}

impl fmt::Display for MalformedReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ImpossiblePacketLength { total_packet_len } => {
                write!(f, "impossible totalPacketLen {total_packet_len}")
            }
            Self::TooManyTlvs { num_tlvs } => {
                write!(f, "numTLVs {num_tlvs} cannot fit in the packet")
            }
            Self::TlvOverrun { tlv_type, length } => write!(
                f,
                "TLV type {tlv_type} of length {length} runs past the end of the packet"
            ),
            Self::BadTlvLength { tlv_type, length } => write!(
                f,
                "TLV type {tlv_type} has length {length}, which its layout does not allow"
            ),
            Self::CutShort { next_magic_at } => write!(
                f,
                "cut short: the next frame's magic word starts at byte {next_magic_at}"
            ),
            Self::BadQFormat { q_format } => {
                write!(f, "xyzQFormat {q_format} is larger than 15")
            }
        }
    }
}

/// What the decoder has seen so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecoderStats {
    /// Bytes pushed into the decoder.
    pub bytes_in: u64,
    /// Complete frames decoded and handed out.
    pub frames: u64,
    /// Bytes that belonged to no decoded frame (garbage, rejected or
    /// truncated frames).
    pub skipped_bytes: u64,
    /// Frames that began with the magic word but were rejected.
    pub malformed_frames: u64,
    /// Frames cut off by the end of the stream ([`TlvStreamDecoder::finish`]).
    pub truncated_frames: u64,
    /// Points beyond [`DecoderLimits::max_points`], summed over frames.
    pub points_dropped: u64,
    /// The reason the most recent malformed frame was rejected.
    pub last_malformed: Option<MalformedReason>,
}

/// A streaming decoder for the UART data port: push bytes in chunks of any
/// size; every complete, well-formed frame is handed to a callback.
///
/// It never buffers more than [`DecoderLimits::max_packet_bytes`] and never
/// allocates after [`TlvStreamDecoder::new`].
#[derive(Debug)]
pub struct TlvStreamDecoder {
    limits: DecoderLimits,
    buffer: Vec<u8>,
    frame: UartFrame,
    stats: DecoderStats,
    /// How far the buffered frame has been searched for a magic word that
    /// would mean it was cut short (so that byte-wise feeding stays linear).
    searched_for_next_magic: usize,
}

impl TlvStreamDecoder {
    /// A decoder with its buffers reserved for `limits`.
    pub fn new(limits: DecoderLimits) -> Self {
        // The buffer must at least hold a header, or no frame could be read.
        let capacity = limits
            .max_packet_bytes
            .max(HeaderFormat::Xwr16xx.len_bytes());
        Self {
            limits: DecoderLimits {
                max_packet_bytes: capacity,
                ..limits
            },
            buffer: Vec::with_capacity(capacity),
            frame: UartFrame::with_capacity(
                limits.max_points,
                limits.max_profile_bins,
                limits.max_tlvs,
            ),
            stats: DecoderStats::default(),
            searched_for_next_magic: MAGIC_WORD.len(),
        }
    }

    /// The limits in force (`max_packet_bytes` raised to at least a header).
    pub fn limits(&self) -> DecoderLimits {
        self.limits
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes held while waiting for the rest of a frame.
    pub fn buffered_bytes(&self) -> usize {
        self.buffer.len()
    }

    /// Feeds the next chunk of the stream; calls `on_frame` for every frame
    /// completed by it, in stream order.
    pub fn push(&mut self, mut bytes: &[u8], mut on_frame: impl FnMut(&UartFrame)) {
        self.stats.bytes_in += bytes.len() as u64;
        while !bytes.is_empty() {
            let room = self.limits.max_packet_bytes - self.buffer.len();
            let (now, later) = bytes.split_at(room.min(bytes.len()));
            self.buffer.extend_from_slice(now);
            bytes = later;
            self.decode_buffered(&mut on_frame);
        }
    }

    /// Ends the stream: whatever is still buffered (a frame cut off by the end
    /// of the capture, or garbage) is counted as skipped. The decoder is then
    /// ready for a new stream, its counters kept.
    pub fn finish(&mut self) -> DecoderStats {
        if self.buffer.starts_with(&MAGIC_WORD) {
            self.stats.truncated_frames += 1;
        }
        self.discard(self.buffer.len());
        self.stats
    }

    fn decode_buffered(&mut self, on_frame: &mut impl FnMut(&UartFrame)) {
        loop {
            match find_magic(&self.buffer) {
                Some(0) => {}
                Some(start) => self.discard(start),
                None => {
                    let keep = partial_magic_suffix_len(&self.buffer);
                    self.discard(self.buffer.len() - keep);
                    return;
                }
            }
            let Some(header_format) = self.header_format() else {
                return;
            };
            let header_len = header_format.len_bytes();
            if self.buffer.len() < header_len {
                return;
            }
            let header = parse_header(&self.buffer[..header_len], header_format);
            let total_len = header.total_packet_len as usize;
            if total_len < header_len || total_len > self.limits.max_packet_bytes {
                self.reject(MalformedReason::ImpossiblePacketLength {
                    total_packet_len: header.total_packet_len,
                });
                continue;
            }
            if let Some(next_magic_at) = self.next_magic_within(total_len) {
                self.reject(MalformedReason::CutShort { next_magic_at });
                continue;
            }
            if self.buffer.len() < total_len {
                return;
            }
            self.frame.clear();
            self.frame.header = header;
            match decode_tlvs(&self.buffer[header_len..total_len], &mut self.frame) {
                Ok(()) => {
                    self.stats.frames += 1;
                    self.stats.points_dropped += u64::from(self.frame.points_dropped);
                    on_frame(&self.frame);
                    self.consume(total_len);
                }
                Err(reason) => self.reject(reason),
            }
        }
    }

    /// Searches the buffered part of the frame at the start of the buffer
    /// (its first `total_len` bytes) for the start of another frame.
    fn next_magic_within(&mut self, total_len: usize) -> Option<usize> {
        let end = self.buffer.len().min(total_len);
        // A magic word may straddle the end of what was searched before.
        let from = self
            .searched_for_next_magic
            .saturating_sub(MAGIC_WORD.len() - 1)
            .max(1);
        self.searched_for_next_magic = end;
        find_magic(&self.buffer[from..end]).map(|offset| from + offset)
    }

    /// The header variant of the frame at the start of the buffer, once
    /// enough of it is buffered to tell.
    fn header_format(&self) -> Option<HeaderFormat> {
        if let Some(format) = self.limits.header_format {
            return Some(format);
        }
        let platform = self.buffer.get(16..HEADER_PREFIX_BYTES)?;
        let platform = u32::from_le_bytes(platform.try_into().ok()?);
        Some(HeaderFormat::for_platform(platform))
    }

    /// Rejects the frame at the start of the buffer: its first byte is
    /// dropped and the search for the magic word resumes right after it, so
    /// that a real frame hidden inside a false or cut-off one is still found.
    fn reject(&mut self, reason: MalformedReason) {
        self.stats.malformed_frames += 1;
        self.stats.last_malformed = Some(reason);
        self.discard(1);
    }

    fn discard(&mut self, len: usize) {
        self.stats.skipped_bytes += len as u64;
        self.consume(len);
    }

    fn consume(&mut self, len: usize) {
        self.searched_for_next_magic = MAGIC_WORD.len();
        self.buffer.copy_within(len.., 0);
        self.buffer.truncate(self.buffer.len() - len);
    }
}

fn find_magic(bytes: &[u8]) -> Option<usize> {
    bytes
        .windows(MAGIC_WORD.len())
        .position(|window| window == MAGIC_WORD)
}

/// Length of the longest tail of `bytes` that is a proper prefix of the magic
/// word (the start of a magic word cut by the chunk boundary).
fn partial_magic_suffix_len(bytes: &[u8]) -> usize {
    (1..MAGIC_WORD.len())
        .rev()
        .find(|&len| bytes.len() >= len && bytes[bytes.len() - len..] == MAGIC_WORD[..len])
        .unwrap_or(0)
}

/// Reads the header words; `bytes` holds exactly the header.
fn parse_header(bytes: &[u8], format: HeaderFormat) -> FrameHeader {
    let word = |index: usize| {
        let offset = MAGIC_WORD.len() + 4 * index;
        u32::from_le_bytes([
            bytes[offset],
            bytes[offset + 1],
            bytes[offset + 2],
            bytes[offset + 3],
        ])
    };
    FrameHeader {
        version: SdkVersion::from_word(word(0)),
        total_packet_len: word(1),
        platform: word(2),
        frame_number: word(3),
        time_cpu_cycles: word(4),
        num_detected_obj: word(5),
        num_tlvs: word(6),
        sub_frame_number: match format {
            HeaderFormat::Xwr16xx => Some(word(7)),
            HeaderFormat::Xwr14xx => None,
        },
    }
}

/// Decodes the TLVs of one packet (`body` = everything after the header,
/// padding included) into `frame`, whose header is already set.
fn decode_tlvs(body: &[u8], frame: &mut UartFrame) -> Result<(), MalformedReason> {
    let num_tlvs = frame.header.num_tlvs;
    if num_tlvs as usize > body.len() / TLV_HEADER_BYTES {
        return Err(MalformedReason::TooManyTlvs { num_tlvs });
    }
    let layout = frame.header.version.point_layout();
    let mut cursor = LeCursor::new(body);
    for _ in 0..num_tlvs {
        let (Some(tlv_type), Some(length)) = (cursor.u32(), cursor.u32()) else {
            return Err(MalformedReason::TooManyTlvs { num_tlvs });
        };
        let payload = cursor
            .take(length as usize)
            .ok_or(MalformedReason::TlvOverrun { tlv_type, length })?;
        if frame.tlv_types.len() < frame.tlv_types.capacity() {
            frame.tlv_types.push(tlv_type);
        } else {
            frame.tlv_types_dropped += 1;
        }
        let bad_length = MalformedReason::BadTlvLength { tlv_type, length };
        match tlv_type {
            tlv_type::DETECTED_POINTS => decode_points(payload, layout, frame, bad_length)?,
            tlv_type::RANGE_PROFILE => {
                frame.profile_bins_dropped +=
                    decode_profile(payload, &mut frame.range_profile).ok_or(bad_length)?;
            }
            tlv_type::NOISE_PROFILE => {
                frame.profile_bins_dropped +=
                    decode_profile(payload, &mut frame.noise_profile).ok_or(bad_length)?;
            }
            tlv_type::STATS => frame.stats = Some(decode_stats(payload).ok_or(bad_length)?),
            tlv_type::DETECTED_POINTS_SIDE_INFO => {
                decode_side_info(payload, frame).ok_or(bad_length)?;
            }
            tlv_type::TEMPERATURE_STATS => {
                frame.temperature = Some(decode_temperature(payload).ok_or(bad_length)?);
            }
            // Heat maps and types this decoder does not know: skipped by length.
            _ => {}
        }
    }
    // What follows the last TLV is padding: arbitrary bytes, never parsed.
    Ok(())
}

fn decode_points(
    payload: &[u8],
    layout: PointLayout,
    frame: &mut UartFrame,
    bad_length: MalformedReason,
) -> Result<(), MalformedReason> {
    const Q_FORMAT_OBJECT_BYTES: usize = 12;
    const FLOAT_OBJECT_BYTES: usize = 16;
    let mut cursor = LeCursor::new(payload);
    let keep = |frame: &mut UartFrame, point: DetectedPoint| {
        if frame.points.len() < frame.points.capacity() {
            frame.points.push(point);
        } else {
            frame.points_dropped += 1;
        }
    };
    match layout {
        PointLayout::QFormat => {
            let (Some(count), Some(q_format)) = (cursor.u16(), cursor.u16()) else {
                return Err(bad_length);
            };
            if cursor.remaining() != usize::from(count) * Q_FORMAT_OBJECT_BYTES {
                return Err(bad_length);
            }
            if q_format > 15 {
                return Err(MalformedReason::BadQFormat { q_format });
            }
            let scale = 1.0 / f32::from(1u16 << q_format);
            for _ in 0..count {
                let fields = (
                    cursor.u16(),
                    cursor.i16(),
                    cursor.u16(),
                    cursor.i16(),
                    cursor.i16(),
                    cursor.i16(),
                );
                let (Some(range_idx), Some(doppler_idx), Some(peak_val), Some(x), Some(y), Some(z)) =
                    fields
                else {
                    return Err(bad_length);
                };
                let point = DetectedPoint {
                    x_m: f32::from(x) * scale,
                    y_m: f32::from(y) * scale,
                    z_m: f32::from(z) * scale,
                    range_idx: Some(range_idx),
                    doppler_idx: Some(doppler_idx),
                    peak_val: Some(peak_val),
                    ..DetectedPoint::default()
                };
                keep(frame, point);
            }
        }
        PointLayout::Float => {
            if !payload.len().is_multiple_of(FLOAT_OBJECT_BYTES) {
                return Err(bad_length);
            }
            while let (Some(x_m), Some(y_m), Some(z_m), Some(velocity_mps)) =
                (cursor.f32(), cursor.f32(), cursor.f32(), cursor.f32())
            {
                let point = DetectedPoint {
                    x_m,
                    y_m,
                    z_m,
                    velocity_mps: Some(velocity_mps),
                    ..DetectedPoint::default()
                };
                keep(frame, point);
            }
        }
    }
    Ok(())
}

/// Appends the profile's bins that fit; returns how many did not, or `None`
/// for an odd payload length.
fn decode_profile(payload: &[u8], profile: &mut Vec<u16>) -> Option<u32> {
    if !payload.len().is_multiple_of(2) {
        return None;
    }
    let mut dropped = 0;
    for bin in payload.chunks_exact(2) {
        if profile.len() < profile.capacity() {
            profile.push(u16::from_le_bytes([bin[0], bin[1]]));
        } else {
            dropped += 1;
        }
    }
    Some(dropped)
}

fn decode_stats(payload: &[u8]) -> Option<FrameStats> {
    let mut cursor = LeCursor::new(payload);
    Some(FrameStats {
        inter_frame_processing_time: cursor.u32()?,
        transmit_output_time: cursor.u32()?,
        inter_frame_processing_margin: cursor.u32()?,
        inter_chirp_processing_margin: cursor.u32()?,
        active_frame_cpu_load: cursor.u32()?,
        inter_frame_cpu_load: cursor.u32()?,
    })
}

/// Merges per-point SNR and noise (0.1 dB units) into the points decoded so
/// far; the TLV must carry one entry per point the frame carried.
fn decode_side_info(payload: &[u8], frame: &mut UartFrame) -> Option<()> {
    const ENTRY_BYTES: usize = 4;
    let carried = frame.points.len() + frame.points_dropped as usize;
    if payload.len() != carried * ENTRY_BYTES {
        return None;
    }
    for (point, entry) in frame
        .points
        .iter_mut()
        .zip(payload.chunks_exact(ENTRY_BYTES))
    {
        let snr = i16::from_le_bytes([entry[0], entry[1]]);
        let noise = i16::from_le_bytes([entry[2], entry[3]]);
        point.snr_db = Some(f32::from(snr) * 0.1);
        point.noise_db = Some(f32::from(noise) * 0.1);
    }
    Some(())
}

fn decode_temperature(payload: &[u8]) -> Option<TemperatureStats> {
    let mut cursor = LeCursor::new(payload);
    let mut stats = TemperatureStats {
        temp_report_valid: cursor.i32()?,
        time: cursor.u32()?,
        sensors_deg_c: [0; TEMPERATURE_SENSORS],
    };
    for sensor in &mut stats.sensors_deg_c {
        *sensor = cursor.i16()?;
    }
    Some(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tlv::{encode_frame, EncodeFrame, RawTlv};

    const SDK2: SdkVersion = SdkVersion::from_word(0x0201_0004);
    const SDK3: SdkVersion = SdkVersion::from_word(0x0305_0004);

    fn point(x_m: f32, y_m: f32) -> DetectedPoint {
        DetectedPoint {
            x_m,
            y_m,
            range_idx: Some(10),
            doppler_idx: Some(-1),
            peak_val: Some(300),
            ..DetectedPoint::default()
        }
    }

    fn encoded(frame: &EncodeFrame<'_>) -> Vec<u8> {
        let mut out = Vec::new();
        encode_frame(frame, &mut out).unwrap();
        out
    }

    /// Decodes `stream` in one push and returns the frame numbers and stats.
    fn decode_all(limits: DecoderLimits, stream: &[u8]) -> (Vec<u32>, DecoderStats) {
        let mut decoder = TlvStreamDecoder::new(limits);
        let mut numbers = Vec::new();
        decoder.push(stream, |frame| numbers.push(frame.header.frame_number));
        (numbers, decoder.finish())
    }

    #[test]
    fn packets_are_padded_to_32_bytes_and_padding_is_skipped() {
        let bytes = encoded(&EncodeFrame {
            points: &[point(0.5, 1.0)],
            padding_byte: 0x02, // looks like the start of a magic word
            ..EncodeFrame::new(SDK2)
        });
        assert_eq!(bytes.len() % 32, 0);
        let (numbers, stats) = decode_all(DecoderLimits::default(), &bytes);
        assert_eq!(numbers, [0]);
        assert_eq!(stats.skipped_bytes, 0);
        assert_eq!(stats.malformed_frames, 0);
    }

    #[test]
    fn sdk2_points_are_scaled_by_their_q_format() {
        let bytes = encoded(&EncodeFrame {
            points: &[point(0.5, 1.25)],
            q_format: 9,
            ..EncodeFrame::new(SDK2)
        });
        // rangeIdx, dopplerIdx, peakVal, then x = 0.5·2⁹ = 256, y = 640.
        let object = &bytes[40 + 8 + 4..40 + 8 + 4 + 12];
        assert_eq!(object, [10, 0, 0xff, 0xff, 44, 1, 0, 1, 128, 2, 0, 0]);
        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut points = Vec::new();
        decoder.push(&bytes, |frame| points.extend_from_slice(&frame.points));
        assert_eq!(points, [point(0.5, 1.25)]);
    }

    #[test]
    fn sdk3_float_points_and_side_info_decode() {
        let sent = DetectedPoint {
            x_m: 0.1,
            y_m: 2.0,
            z_m: -0.05,
            velocity_mps: Some(-0.5),
            snr_db: Some(f32::from(215i16) * 0.1),
            noise_db: Some(f32::from(-43i16) * 0.1),
            ..DetectedPoint::default()
        };
        let bytes = encoded(&EncodeFrame {
            points: &[sent],
            side_info: true,
            ..EncodeFrame::new(SDK3)
        });
        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut got = Vec::new();
        decoder.push(&bytes, |frame| {
            assert_eq!(frame.tlv_types, [1, 7]);
            got.extend_from_slice(&frame.points);
        });
        assert_eq!(got, [sent]);
    }

    #[test]
    fn the_14xx_header_is_36_bytes_without_sub_frame_number() {
        let bytes = encoded(&EncodeFrame {
            header_format: HeaderFormat::Xwr14xx,
            platform: 0xa1443,
            frame_number: 3,
            points: &[point(0.25, 1.0)],
            ..EncodeFrame::new(SdkVersion::from_word(0x0107_0000))
        });
        assert_eq!(u32::from_le_bytes(bytes[32..36].try_into().unwrap()), 1); // numTLVs
        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut headers = Vec::new();
        decoder.push(&bytes, |frame| headers.push(frame.header));
        assert_eq!(headers.len(), 1);
        assert_eq!(headers[0].sub_frame_number, None);
        assert_eq!(headers[0].frame_number, 3);
    }

    #[test]
    fn unknown_tlv_types_are_skipped_by_length() {
        let heat_map = [0x55u8; 100];
        let bytes = encoded(&EncodeFrame {
            extra_tlvs: &[
                RawTlv {
                    tlv_type: 4,
                    payload: &heat_map,
                },
                RawTlv {
                    tlv_type: 0x1234,
                    payload: &[1, 2, 3],
                },
            ],
            stats: Some(FrameStats {
                active_frame_cpu_load: 12,
                ..FrameStats::default()
            }),
            ..EncodeFrame::new(SDK2)
        });
        let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
        let mut seen = 0;
        decoder.push(&bytes, |frame| {
            assert_eq!(frame.tlv_types, [6, 4, 0x1234]);
            assert_eq!(frame.stats.unwrap().active_frame_cpu_load, 12);
            seen += 1;
        });
        assert_eq!(seen, 1);
    }

    #[test]
    fn a_stream_starting_and_ending_mid_frame_yields_the_whole_frames() {
        let mut stream = Vec::new();
        for frame_number in 0..3 {
            stream.extend(encoded(&EncodeFrame {
                frame_number,
                points: &[point(0.5, 1.0)],
                ..EncodeFrame::new(SDK2)
            }));
        }
        let frame_len = stream.len() / 3;
        let cut = &stream[frame_len / 2..stream.len() - 10];
        let (numbers, stats) = decode_all(DecoderLimits::default(), cut);
        assert_eq!(numbers, [1]);
        assert_eq!(stats.truncated_frames, 1);
        assert_eq!(
            stats.skipped_bytes as usize,
            cut.len() - frame_len,
            "every byte outside frame 1 is counted as skipped"
        );
    }

    #[test]
    fn a_magic_word_split_across_chunks_is_found() {
        let bytes = encoded(&EncodeFrame::new(SDK2));
        for split in 1..MAGIC_WORD.len() {
            let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
            let mut count = 0;
            decoder.push(&[0x02, 0x01], |_| count += 1);
            decoder.push(&bytes[..split], |_| count += 1);
            decoder.push(&bytes[split..], |_| count += 1);
            assert_eq!(count, 1, "split at {split}");
            assert_eq!(decoder.stats().skipped_bytes, 2);
        }
    }

    #[test]
    fn impossible_packet_lengths_are_rejected_and_the_next_frame_found() {
        let good = encoded(&EncodeFrame {
            frame_number: 9,
            ..EncodeFrame::new(SDK2)
        });
        for total_len in [0u32, 39, 1 << 20, u32::MAX] {
            let mut bad = good.clone();
            bad[12..16].copy_from_slice(&total_len.to_le_bytes());
            let stream = [bad.clone(), good.clone()].concat();
            let limits = DecoderLimits {
                max_packet_bytes: 4096,
                ..DecoderLimits::default()
            };
            let (numbers, stats) = decode_all(limits, &stream);
            assert_eq!(numbers, [9], "totalPacketLen {total_len}");
            assert_eq!(stats.malformed_frames, 1);
            assert_eq!(stats.skipped_bytes as usize, bad.len());
            assert_eq!(
                stats.last_malformed,
                Some(MalformedReason::ImpossiblePacketLength {
                    total_packet_len: total_len
                })
            );
        }
    }

    #[test]
    fn a_tlv_length_past_the_packet_is_rejected_without_reading_past_it() {
        let mut bad = encoded(&EncodeFrame {
            points: &[point(0.5, 1.0)],
            ..EncodeFrame::new(SDK2)
        });
        bad[44..48].copy_from_slice(&u32::MAX.to_le_bytes()); // TLV 1's length
        let (numbers, stats) = decode_all(DecoderLimits::default(), &bad);
        assert!(numbers.is_empty());
        assert_eq!(stats.malformed_frames, 1);
        assert_eq!(
            stats.last_malformed,
            Some(MalformedReason::TlvOverrun {
                tlv_type: 1,
                length: u32::MAX
            })
        );
    }

    #[test]
    fn a_frame_cut_short_by_the_next_frame_is_rejected_and_the_next_one_kept() {
        let first = encoded(&EncodeFrame {
            frame_number: 1,
            points: &[point(0.5, 1.0); 4],
            ..EncodeFrame::new(SDK2)
        });
        let second = encoded(&EncodeFrame {
            frame_number: 2,
            points: &[point(0.5, 1.0); 4],
            ..EncodeFrame::new(SDK2)
        });
        let stream = [&first[..60], &second[..], &second[..]].concat();
        let (numbers, stats) = decode_all(DecoderLimits::default(), &stream);
        assert_eq!(numbers, [2, 2]);
        assert_eq!(stats.malformed_frames, 1);
        assert_eq!(stats.skipped_bytes, 60);
        assert_eq!(
            stats.last_malformed,
            Some(MalformedReason::CutShort { next_magic_at: 60 })
        );
    }

    #[test]
    fn points_beyond_capacity_are_counted_not_stored() {
        let bytes = encoded(&EncodeFrame {
            points: &[point(0.5, 1.0); 5],
            range_profile: Some(&[7; 10]),
            ..EncodeFrame::new(SDK2)
        });
        let limits = DecoderLimits {
            max_points: 3,
            max_profile_bins: 4,
            ..DecoderLimits::default()
        };
        let mut decoder = TlvStreamDecoder::new(limits);
        decoder.push(&bytes, |frame| {
            assert_eq!(frame.points.len(), 3);
            assert_eq!(frame.points_dropped, 2);
            assert_eq!(frame.range_profile, [7; 4]);
            assert_eq!(frame.profile_bins_dropped, 6);
        });
        assert_eq!(decoder.stats().points_dropped, 2);
        assert_eq!(decoder.stats().frames, 1);
    }

    #[test]
    fn a_q_format_above_15_is_malformed() {
        let mut bad = encoded(&EncodeFrame {
            points: &[point(0.5, 1.0)],
            ..EncodeFrame::new(SDK2)
        });
        bad[50..52].copy_from_slice(&16u16.to_le_bytes());
        let (_, stats) = decode_all(DecoderLimits::default(), &bad);
        assert_eq!(
            stats.last_malformed,
            Some(MalformedReason::BadQFormat { q_format: 16 })
        );
    }

    #[test]
    fn the_buffer_never_exceeds_the_packet_limit() {
        let limits = DecoderLimits {
            max_packet_bytes: 256,
            ..DecoderLimits::default()
        };
        let mut decoder = TlvStreamDecoder::new(limits);
        let mut garbage = MAGIC_WORD.to_vec();
        garbage.extend_from_slice(&[0u8; 2000]);
        decoder.push(&garbage, |_| panic!("no frame in garbage"));
        assert!(decoder.buffered_bytes() <= 256);
        let stats = decoder.finish();
        assert_eq!(stats.skipped_bytes, garbage.len() as u64);
    }
}
