//! The decoded contents of one UART data-port frame.

use std::fmt;

use crate::geometry::{chip_point_to_polar, BoardOrientation, PolarTarget};

/// The mmWave SDK version of the firmware that produced a frame, as packed in
/// the header's `version` word (`major<<24 | minor<<16 | bugfix<<8 | build`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct SdkVersion {
    /// Major version: below 3 the points use the Q-format layout, from 3 on floats.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// Bug-fix version.
    pub bugfix: u8,
    /// Build number.
    pub build: u8,
}

impl SdkVersion {
    /// Unpacks the header's `version` word.
    pub const fn from_word(word: u32) -> Self {
        let [build, bugfix, minor, major] = word.to_le_bytes();
        Self {
            major,
            minor,
            bugfix,
            build,
        }
    }

    /// Packs the version into the header's `version` word.
    pub const fn to_word(self) -> u32 {
        u32::from_le_bytes([self.build, self.bugfix, self.minor, self.major])
    }

    /// The detected-points layout this SDK generation writes.
    pub const fn point_layout(self) -> PointLayout {
        if self.major >= 3 {
            PointLayout::Float
        } else {
            PointLayout::QFormat
        }
    }
}

impl fmt::Display for SdkVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{}.{}.{}",
            self.major, self.minor, self.bugfix, self.build
        )
    }
}

/// How the detected-points TLV (type 1) lays out its objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointLayout {
    /// SDK 1.x–2.x: a descriptor (u16 count, u16 xyzQFormat), then 12 bytes per
    /// object (u16 rangeIdx, i16 dopplerIdx, u16 peakVal, i16 x, y, z).
    QFormat,
    /// SDK 3.x: 16 bytes per object (f32 x, y, z in m, f32 velocity in m/s).
    Float,
}

/// The frame-header variant: xWR16xx (and later chips) carry a 40-byte header
/// ending in `subFrameNumber`; xWR14xx a 36-byte one without it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeaderFormat {
    /// 40 bytes, with `subFrameNumber`.
    Xwr16xx,
    /// 36 bytes, without `subFrameNumber`.
    Xwr14xx,
}

impl HeaderFormat {
    /// Header length in bytes, magic word included.
    pub const fn len_bytes(self) -> usize {
        match self {
            Self::Xwr16xx => 40,
            Self::Xwr14xx => 36,
        }
    }

    /// The header variant a chip writes, from the header's `platform` word
    /// (0xA1443, 0xA1243, ... are xWR14xx/12xx parts; everything else uses the
    /// 40-byte header).
    pub const fn for_platform(platform: u32) -> Self {
        match (platform >> 8) & 0xfff {
            0xa14 | 0xa12 => Self::Xwr14xx,
            _ => Self::Xwr16xx,
        }
    }
}

/// The fixed header of a UART frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameHeader {
    /// Firmware SDK version.
    pub version: SdkVersion,
    /// Packet length in bytes, header and padding included.
    pub total_packet_len: u32,
    /// Chip identifier, e.g. 0xA1642.
    pub platform: u32,
    /// Frame counter of the device (consecutive while no frame is lost).
    pub frame_number: u32,
    /// CPU cycle counter at the frame's time.
    pub time_cpu_cycles: u32,
    /// Number of detected objects the chip reports.
    pub num_detected_obj: u32,
    /// Number of TLVs that follow the header.
    pub num_tlvs: u32,
    /// Sub-frame index (advanced frame mode); `None` for the 36-byte header.
    pub sub_frame_number: Option<u32>,
}

/// One detected point as the chip reports it, in the chip's own frame
/// (x along the antenna array, y along the boresight, z across).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DetectedPoint {
    /// x in metres (along the antenna array).
    pub x_m: f32,
    /// y in metres (along the boresight).
    pub y_m: f32,
    /// z in metres.
    pub z_m: f32,
    /// Radial velocity in m/s (SDK 3.x only; SDK 2.x reports a Doppler index).
    pub velocity_mps: Option<f32>,
    /// Range bin (SDK 2.x only).
    pub range_idx: Option<u16>,
    /// Signed Doppler bin (SDK 2.x only).
    pub doppler_idx: Option<i16>,
    /// Peak value of the detection (SDK 2.x only), linear, device units.
    pub peak_val: Option<u16>,
    /// Signal-to-noise ratio in dB, from the side-info TLV (SDK 3.x).
    pub snr_db: Option<f32>,
    /// Noise level in dB, from the side-info TLV (SDK 3.x).
    pub noise_db: Option<f32>,
}

impl DetectedPoint {
    /// The point's range and angle of arrival per the sensor-frame
    /// conventions ([`crate::geometry`]).
    pub fn polar(&self, orientation: BoardOrientation) -> PolarTarget {
        chip_point_to_polar([self.x_m, self.y_m, self.z_m], orientation)
    }
}

/// The demo's timing statistics (TLV type 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameStats {
    /// Inter-frame processing time, CPU cycles or µs as the SDK reports it.
    pub inter_frame_processing_time: u32,
    /// Time spent sending the previous frame's output.
    pub transmit_output_time: u32,
    /// Inter-frame processing margin.
    pub inter_frame_processing_margin: u32,
    /// Inter-chirp processing margin.
    pub inter_chirp_processing_margin: u32,
    /// Active-frame CPU load in percent.
    pub active_frame_cpu_load: u32,
    /// Inter-frame CPU load in percent.
    pub inter_frame_cpu_load: u32,
}

/// Number of temperature sensors in the temperature TLV (type 9).
pub const TEMPERATURE_SENSORS: usize = 10;

/// The chip's temperature report (TLV type 9, SDK 3.x).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TemperatureStats {
    /// The SDK's `tempReportValid` word, kept as reported.
    pub temp_report_valid: i32,
    /// Time of the report, device units.
    pub time: u32,
    /// Sensor temperatures in °C.
    pub sensors_deg_c: [i16; TEMPERATURE_SENSORS],
}

/// One decoded frame. The decoder owns and reuses it: its vectors keep the
/// capacity reserved at construction and never grow past it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UartFrame {
    /// The frame header.
    pub header: FrameHeader,
    /// TLV types in the order they appeared, known and unknown alike.
    pub tlv_types: Vec<u32>,
    /// TLVs not listed in `tlv_types` because it was full.
    pub tlv_types_dropped: u32,
    /// Detected points (type 1), with side info (type 7) merged in.
    pub points: Vec<DetectedPoint>,
    /// Points the frame carried beyond the decoder's point capacity.
    pub points_dropped: u32,
    /// Range profile (type 2): log2 magnitude per range bin, Q9.
    pub range_profile: Vec<u16>,
    /// Noise profile (type 3): same encoding as the range profile.
    pub noise_profile: Vec<u16>,
    /// Profile bins beyond the decoder's profile capacity.
    pub profile_bins_dropped: u32,
    /// Timing statistics (type 6), when present.
    pub stats: Option<FrameStats>,
    /// Temperature report (type 9), when present.
    pub temperature: Option<TemperatureStats>,
}

impl UartFrame {
    /// An empty frame with room for the given numbers of points, profile bins
    /// and TLV types, reserved now so that decoding never allocates.
    pub fn with_capacity(max_points: usize, max_profile_bins: usize, max_tlvs: usize) -> Self {
        Self {
            tlv_types: Vec::with_capacity(max_tlvs),
            points: Vec::with_capacity(max_points),
            range_profile: Vec::with_capacity(max_profile_bins),
            noise_profile: Vec::with_capacity(max_profile_bins),
            ..Self::default()
        }
    }

    /// Empties the frame, keeping its capacity.
    pub fn clear(&mut self) {
        self.header = FrameHeader::default();
        self.tlv_types.clear();
        self.tlv_types_dropped = 0;
        self.points.clear();
        self.points_dropped = 0;
        self.range_profile.clear();
        self.noise_profile.clear();
        self.profile_bins_dropped = 0;
        self.stats = None;
        self.temperature = None;
    }
}

/// Converts a range- or noise-profile value (log2 magnitude, Q9) to dB.
pub fn profile_value_to_db(value: u16) -> f32 {
    const DB_PER_LOG2: f32 = 6.020_6; // 20·log10(2)
    f32::from(value) / 512.0 * DB_PER_LOG2
}
