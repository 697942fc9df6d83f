//! Writes UART frames of either SDK generation, byte for byte as the demo
//! firmware lays them out (used by the simulator and the tests).

use super::types::{
    DetectedPoint, FrameStats, HeaderFormat, PointLayout, SdkVersion, TemperatureStats,
};
use super::{tlv_type, MAGIC_WORD, PACKET_ALIGN_BYTES, TLV_HEADER_BYTES};

/// A TLV given as raw bytes: a heat map, or a type the decoder does not know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawTlv<'a> {
    /// The TLV type.
    pub tlv_type: u32,
    /// The payload, written as it is.
    pub payload: &'a [u8],
}

/// Everything one encoded frame carries. Start from [`EncodeFrame::new`] and
/// set what differs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncodeFrame<'a> {
    /// Firmware version written into the header; its major version chooses
    /// the points layout.
    pub version: SdkVersion,
    /// Header variant.
    pub header_format: HeaderFormat,
    /// Chip identifier.
    pub platform: u32,
    /// Frame counter.
    pub frame_number: u32,
    /// CPU cycle counter.
    pub time_cpu_cycles: u32,
    /// Sub-frame index (40-byte header only).
    pub sub_frame_number: u32,
    /// Detected points; SDK 2.x writes their range/Doppler indices and peak
    /// value (0 where `None`), SDK 3.x their velocity (0 where `None`).
    pub points: &'a [DetectedPoint],
    /// Fractional bits of the SDK 2.x point coordinates.
    pub q_format: u16,
    /// Write a side-info TLV (type 7) with each point's SNR and noise (0 dB
    /// where `None`).
    pub side_info: bool,
    /// Range profile (type 2), log2 magnitude Q9 per bin.
    pub range_profile: Option<&'a [u16]>,
    /// Noise profile (type 3).
    pub noise_profile: Option<&'a [u16]>,
    /// Timing statistics (type 6).
    pub stats: Option<FrameStats>,
    /// Temperature report (type 9).
    pub temperature: Option<TemperatureStats>,
    /// Further TLVs, written after the others in the given order.
    pub extra_tlvs: &'a [RawTlv<'a>],
    /// The value of every padding byte (real devices leave arbitrary bytes).
    pub padding_byte: u8,
}

impl<'a> EncodeFrame<'a> {
    /// An empty xWR16xx (platform 0xA1642) frame 0 of the given SDK version,
    /// Q-format 7 coordinates, no optional TLVs.
    pub fn new(version: SdkVersion) -> Self {
        Self {
            version,
            header_format: HeaderFormat::Xwr16xx,
            platform: 0x000a_1642,
            frame_number: 0,
            time_cpu_cycles: 0,
            sub_frame_number: 0,
            points: &[],
            q_format: 7,
            side_info: false,
            range_profile: None,
            noise_profile: None,
            stats: None,
            temperature: None,
            extra_tlvs: &[],
            padding_byte: 0x0f,
        }
    }
}

/// Why a frame could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// An SDK 2.x coordinate does not fit in an i16 at the chosen Q-format.
    #[error("point {index}: coordinate {value_m} m does not fit in Q{q_format}")]
    CoordinateOutOfRange {
        /// Index of the point.
        index: usize,
        /// The coordinate in metres.
        value_m: f32,
        /// The Q-format in use.
        q_format: u16,
    },
    /// The Q-format is larger than 15 bits.
    #[error("xyzQFormat {q_format} is larger than 15")]
    BadQFormat {
        /// The requested Q-format.
        q_format: u16,
    },
    /// More points than the SDK 2.x descriptor's u16 count can say.
    #[error("{count} points do not fit in a frame (at most 65535)")]
    TooManyPoints {
        /// The number of points given.
        count: usize,
    },
    /// The frame would be longer than a u32 length can say.
    #[error("the frame would be longer than 4 GiB")]
    FrameTooLong,
}

/// Appends one frame to `out`; returns the number of bytes written.
pub fn encode_frame(frame: &EncodeFrame<'_>, out: &mut Vec<u8>) -> Result<usize, EncodeError> {
    if frame.q_format > 15 {
        return Err(EncodeError::BadQFormat {
            q_format: frame.q_format,
        });
    }
    let point_count =
        u16::try_from(frame.points.len()).map_err(|_| EncodeError::TooManyPoints {
            count: frame.points.len(),
        })?;
    let start = out.len();
    let header_len = frame.header_format.len_bytes();
    out.extend_from_slice(&MAGIC_WORD);
    out.resize(start + header_len, 0); // header words are filled in at the end

    let mut num_tlvs = 0u32;
    if !frame.points.is_empty() {
        write_tlv(out, tlv_type::DETECTED_POINTS, &mut num_tlvs, |out| {
            write_points(frame, point_count, out)
        })?;
        if frame.side_info {
            write_tlv(
                out,
                tlv_type::DETECTED_POINTS_SIDE_INFO,
                &mut num_tlvs,
                |out| {
                    for point in frame.points {
                        put_i16(out, tenths_of_db(point.snr_db));
                        put_i16(out, tenths_of_db(point.noise_db));
                    }
                    Ok(())
                },
            )?;
        }
    }
    let profiles = [
        (tlv_type::RANGE_PROFILE, frame.range_profile),
        (tlv_type::NOISE_PROFILE, frame.noise_profile),
    ];
    for (profile_type, profile) in profiles {
        if let Some(bins) = profile {
            write_tlv(out, profile_type, &mut num_tlvs, |out| {
                bins.iter().for_each(|&bin| put_u16(out, bin));
                Ok(())
            })?;
        }
    }
    if let Some(stats) = frame.stats {
        write_tlv(out, tlv_type::STATS, &mut num_tlvs, |out| {
            let words = [
                stats.inter_frame_processing_time,
                stats.transmit_output_time,
                stats.inter_frame_processing_margin,
                stats.inter_chirp_processing_margin,
                stats.active_frame_cpu_load,
                stats.inter_frame_cpu_load,
            ];
            words.iter().for_each(|&word| put_u32(out, word));
            Ok(())
        })?;
    }
    if let Some(temperature) = frame.temperature {
        write_tlv(out, tlv_type::TEMPERATURE_STATS, &mut num_tlvs, |out| {
            out.extend_from_slice(&temperature.temp_report_valid.to_le_bytes());
            put_u32(out, temperature.time);
            temperature
                .sensors_deg_c
                .iter()
                .for_each(|&sensor| put_i16(out, sensor));
            Ok(())
        })?;
    }
    for extra in frame.extra_tlvs {
        write_tlv(out, extra.tlv_type, &mut num_tlvs, |out| {
            out.extend_from_slice(extra.payload);
            Ok(())
        })?;
    }

    let unpadded = out.len() - start;
    let total = unpadded.div_ceil(PACKET_ALIGN_BYTES) * PACKET_ALIGN_BYTES;
    out.resize(start + total, frame.padding_byte);
    let total_packet_len = u32::try_from(total).map_err(|_| EncodeError::FrameTooLong)?;

    let words = [
        frame.version.to_word(),
        total_packet_len,
        frame.platform,
        frame.frame_number,
        frame.time_cpu_cycles,
        u32::from(point_count),
        num_tlvs,
        frame.sub_frame_number, // only in the 40-byte header: cut off by the zip below
    ];
    let header = &mut out[start + MAGIC_WORD.len()..start + header_len];
    for (slot, word) in header.chunks_exact_mut(4).zip(words) {
        slot.copy_from_slice(&word.to_le_bytes());
    }
    Ok(total)
}

/// Writes a TLV header, lets `payload` append the payload, then fills in the
/// payload length.
fn write_tlv(
    out: &mut Vec<u8>,
    tlv_type: u32,
    num_tlvs: &mut u32,
    payload: impl FnOnce(&mut Vec<u8>) -> Result<(), EncodeError>,
) -> Result<(), EncodeError> {
    let header_at = out.len();
    put_u32(out, tlv_type);
    put_u32(out, 0);
    payload(out)?;
    let length = out.len() - header_at - TLV_HEADER_BYTES;
    let length = u32::try_from(length).map_err(|_| EncodeError::FrameTooLong)?;
    out[header_at + 4..header_at + TLV_HEADER_BYTES].copy_from_slice(&length.to_le_bytes());
    *num_tlvs += 1;
    Ok(())
}

fn write_points(
    frame: &EncodeFrame<'_>,
    point_count: u16,
    out: &mut Vec<u8>,
) -> Result<(), EncodeError> {
    match frame.version.point_layout() {
        PointLayout::QFormat => {
            put_u16(out, point_count);
            put_u16(out, frame.q_format);
            let scale = f32::from(1u16 << frame.q_format);
            for (index, point) in frame.points.iter().enumerate() {
                let fixed = |value_m: f32| {
                    let scaled = (value_m * scale).round();
                    if (f32::from(i16::MIN)..=f32::from(i16::MAX)).contains(&scaled) {
                        Ok(scaled as i16)
                    } else {
                        Err(EncodeError::CoordinateOutOfRange {
                            index,
                            value_m,
                            q_format: frame.q_format,
                        })
                    }
                };
                let (x, y, z) = (fixed(point.x_m)?, fixed(point.y_m)?, fixed(point.z_m)?);
                put_u16(out, point.range_idx.unwrap_or(0));
                put_i16(out, point.doppler_idx.unwrap_or(0));
                put_u16(out, point.peak_val.unwrap_or(0));
                [x, y, z].iter().for_each(|&value| put_i16(out, value));
            }
        }
        PointLayout::Float => {
            for point in frame.points {
                let values = [
                    point.x_m,
                    point.y_m,
                    point.z_m,
                    point.velocity_mps.unwrap_or(0.0),
                ];
                values
                    .iter()
                    .for_each(|value| out.extend_from_slice(&value.to_le_bytes()));
            }
        }
    }
    Ok(())
}

fn tenths_of_db(value_db: Option<f32>) -> i16 {
    // `as` saturates, which is the right answer for an out-of-range SNR.
    (value_db.unwrap_or(0.0) * 10.0).round() as i16
}

fn put_u16(out: &mut Vec<u8>, value: u16) {
    out.extend_from_slice(&value.to_le_bytes());
}

fn put_i16(out: &mut Vec<u8>, value: i16) {
    out.extend_from_slice(&value.to_le_bytes());
}

fn put_u32(out: &mut Vec<u8>, value: u32) {
    out.extend_from_slice(&value.to_le_bytes());
}
