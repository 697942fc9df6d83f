//! The mmWave SDK demo's UART data-port frames ("TLV" frames).
//!
//! A frame is a magic word, a fixed header, a sequence of type–length–value
//! records and padding to a multiple of 32 bytes. [`TlvStreamDecoder`] takes
//! the byte stream in chunks of any size, resynchronises on the magic word,
//! and hands out each complete frame without allocating; [`encode_frame`]
//! writes frames of either SDK generation (for the simulator and the tests).
//!
//! ```
//! use dimrad_core::tlv::{
//!     encode_frame, DecoderLimits, DetectedPoint, EncodeFrame, SdkVersion, TlvStreamDecoder,
//! };
//!
//! let point = DetectedPoint { x_m: 0.25, y_m: 1.5, ..DetectedPoint::default() };
//! let frame = EncodeFrame {
//!     frame_number: 7,
//!     points: &[point],
//!     ..EncodeFrame::new(SdkVersion::from_word(0x0201_0004))
//! };
//! let mut stream = vec![0xAA; 5]; // a capture may start with garbage
//! encode_frame(&frame, &mut stream).unwrap();
//!
//! let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
//! let mut frame_numbers = Vec::new();
//! for byte in &stream {
//!     decoder.push(std::slice::from_ref(byte), |frame| frame_numbers.push(frame.header.frame_number));
//! }
//! assert_eq!(frame_numbers, [7]);
//! assert_eq!(decoder.stats().skipped_bytes, 5);
//! ```

mod decoder;
mod encoder;
mod le;
mod numbering;
mod types;

pub use decoder::{DecoderLimits, DecoderStats, MalformedReason, TlvStreamDecoder};
pub use encoder::{encode_frame, EncodeError, EncodeFrame, RawTlv};
pub use numbering::{
    recording_max_jump, FrameNumbering, Numbered, NumberingStats, RECORDING_MAX_GAP_S,
};
pub use types::{
    profile_value_to_db, DetectedPoint, FrameHeader, FrameStats, HeaderFormat, PointLayout,
    SdkVersion, TemperatureStats, UartFrame, TEMPERATURE_SENSORS,
};

/// The magic word that opens every frame: the u16 sequence 0x0102, 0x0304,
/// 0x0506, 0x0708, little-endian.
pub const MAGIC_WORD: [u8; 8] = [0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07];

/// Frames are padded to a multiple of this many bytes.
pub const PACKET_ALIGN_BYTES: usize = 32;

/// Length of a TLV's own header (u32 type, u32 length); the length field
/// counts the payload only.
pub const TLV_HEADER_BYTES: usize = 8;

/// TLV type numbers of the mmWave SDK demo.
pub mod tlv_type {
    /// Detected points.
    pub const DETECTED_POINTS: u32 = 1;
    /// Range profile (u16 per bin, log2 magnitude Q9).
    pub const RANGE_PROFILE: u32 = 2;
    /// Noise-floor profile (same encoding as the range profile).
    pub const NOISE_PROFILE: u32 = 3;
    /// Static range–azimuth heat map (complex i16 per bin and virtual antenna).
    pub const AZIMUTH_STATIC_HEAT_MAP: u32 = 4;
    /// Range–Doppler heat map (u16).
    pub const RANGE_DOPPLER_HEAT_MAP: u32 = 5;
    /// Timing statistics (6 × u32).
    pub const STATS: u32 = 6;
    /// Per-point side info (SDK 3.x): i16 SNR and i16 noise in 0.1 dB.
    pub const DETECTED_POINTS_SIDE_INFO: u32 = 7;
    /// Azimuth–elevation heat map (SDK 3.x).
    pub const AZIMUTH_ELEVATION_HEAT_MAP: u32 = 8;
    /// Temperature statistics (SDK 3.x).
    pub const TEMPERATURE_STATS: u32 = 9;
}
