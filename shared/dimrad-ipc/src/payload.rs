//! Every payload type that crosses a process boundary, with its compile-time
//! capacity and layout version.
//!
//! All types are `#[repr(C)]`, plain old data (`bytemuck::Pod`: integers and
//! floats only, without padding, so any bit pattern is a valid value) and
//! carry an explicit iceoryx2 type name, so that every process built from
//! this crate agrees on them. Arrays have a
//! fixed capacity and a length field: only the first `len` entries of a frame
//! are meaningful, and the accessors return exactly those.
//!
//! ```
//! use dimrad_ipc::payload::{IqSample, RadarCubeFrame, MAX_CUBE_SAMPLES};
//!
//! // The shipped profile (144 samples × 4 RX × 16 chirps) fits with margin.
//! assert!(144 * 4 * 16 <= MAX_CUBE_SAMPLES);
//! assert_eq!(core::mem::size_of::<IqSample>(), 4);
//! assert!(core::mem::size_of::<RadarCubeFrame>() > 128 * 1024);
//! ```

use num_complex::Complex;

use bytemuck::{Pod, Zeroable};
use dimrad_core::dca1000::RawFrameLayout;
use iceoryx2::prelude::*;
use thiserror::Error;

use crate::code::code_enum;
use crate::trace::LatencyTrace;

/// Most complex samples a [`RadarCubeFrame`] holds: 16 chirps × 4 RX × 512
/// samples (the shipped profile uses 144 × 4 × 16 = 9216).
pub const MAX_CUBE_SAMPLES: usize = 16 * 4 * 512;
/// Most points a [`PointCloudFrame`] holds (the TLV decoder's default limit).
pub const MAX_POINTS: usize = 512;

/// A type that is published on a DimRad service.
///
/// Payloads are `#[repr(C)]` and `bytemuck::Pod` (the derive checks that
/// they are integers, floats and arrays of them only, without padding), so
/// that every bit pattern of their size is a valid value:
/// [`crate::port::FramePublisher`] writes every byte of a loaned frame
/// before it hands it out, and the copying transport sends them as bytes.
pub trait Payload: ZeroCopySend + Pod + core::fmt::Debug + 'static {
    /// Version of this type's layout; bump it with every change of the type.
    /// Services carry it as an attribute, so that processes built from
    /// different versions fail to connect with a clear error.
    const LAYOUT_VERSION: u32;
    /// The service of this payload below the prefix, e.g. `radar/cube`.
    const TOPIC: &'static str;
    /// Samples each subscriber can queue before the oldest is dropped.
    const SUBSCRIBER_BUFFER: usize;

    /// The common header.
    fn header(&self) -> &FrameHeader;
    /// The common header, mutable.
    fn header_mut(&mut self) -> &mut FrameHeader;

    /// Bytes of this frame a copying transport sends: the whole type, or
    /// for a frame with a partly used array, the bytes up to the end of its
    /// used part (read from the frame's own counts).
    fn wire_len(&self) -> usize {
        size_of::<Self>()
    }
}

/// Implements [`Payload`] for a type whose common header is its `header`
/// field.
macro_rules! impl_payload {
    ($type:ty, version $version:expr, topic $topic:expr, buffer $buffer:expr
     $(, wire_len |$frame:ident| $wire_len:expr)?) => {
        impl $crate::payload::Payload for $type {
            const LAYOUT_VERSION: u32 = $version;
            const TOPIC: &'static str = $topic;
            const SUBSCRIBER_BUFFER: usize = $buffer;

            fn header(&self) -> &$crate::payload::FrameHeader {
                &self.header
            }

            fn header_mut(&mut self) -> &mut $crate::payload::FrameHeader {
                &mut self.header
            }

            $(fn wire_len(&self) -> usize {
                let $frame = self;
                $wire_len
            })?
        }
    };
}
pub(crate) use impl_payload;

code_enum! {
    /// Which kind of source produced a frame ([`FrameHeader::source`]).
    pub enum SourceKind {
        /// The IWR1642's UART data port (radar) or a serial IMU.
        Device = 1 => "device",
        /// The DCA1000's raw-mode UDP stream.
        Dca1000 = 2 => "dca1000",
        /// A recording replayed from files.
        Replay = 3 => "replay",
        /// The simulator, live.
        Sim = 4 => "sim",
    }
}

/// The header every payload starts with.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.FrameHeader")]
pub struct FrameHeader {
    /// The payload type's [`Payload::LAYOUT_VERSION`], written by the publisher.
    pub layout_version: u32,
    /// A [`SourceKind`] code.
    pub source: u32,
    /// The publisher's message counter, from 0, consecutive: a subscriber
    /// that sees a gap has lost messages (its buffer overflowed).
    pub sequence: u64,
    /// The frame's index: the system's own, forward-only across reconnects
    /// and reader restarts (radar frames, docs/sensors.md "Frame indices"),
    /// the sample index (IMU).
    pub frame_index: u64,
    /// Acquisition time in ns on the sensor clock shared by all readers:
    /// CLOCK_MONOTONIC for live sources; for replays, the replay origin plus
    /// the recording's own time (docs/ipc.md, "Clocks").
    pub t_ns: u64,
    /// The latency trace, stamped by every stage.
    pub trace: LatencyTrace,
}

/// One complex ADC sample, the same layout as `num_complex::Complex<i16>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.IqSample")]
pub struct IqSample {
    /// In-phase part.
    pub re: i16,
    /// Quadrature part.
    pub im: i16,
}

/// Views a slice of [`IqSample`] as `Complex<i16>`, for the codecs and the
/// DSP: both are `#[repr(C)]` pairs of `i16` in the order (re, im), and
/// both `Pod`.
pub fn as_complex_mut(samples: &mut [IqSample]) -> &mut [Complex<i16>] {
    bytemuck::cast_slice_mut(samples)
}

/// Read-only version of [`as_complex_mut`].
pub fn as_complex(samples: &[IqSample]) -> &[Complex<i16>] {
    bytemuck::cast_slice(samples)
}

/// Counters of the DCA1000 stream up to and including this frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.CubeStreamStats")]
pub struct CubeStreamStats {
    /// UDP packets received.
    pub packets_received: u64,
    /// Packets lost (sequence gaps not filled by reordering).
    pub packets_lost: u64,
    /// Frames published with every byte.
    pub frames_complete: u64,
    /// Frames published with bytes missing.
    pub frames_incomplete: u64,
    /// Frames that received no packet at all (never published).
    pub frames_without_data: u64,
    /// Datagrams that were not raw-mode packets.
    pub malformed_datagrams: u64,
    /// Reconnections of the source since start-up.
    pub reconnects: u64,
}

/// One raw ADC frame (`[chirp][rx][sample]`, chirps in transmission order),
/// from the DCA1000, a replayed `adc_data.bin` or the simulator.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.RadarCubeFrame")]
pub struct RadarCubeFrame {
    /// Sequence, times and latency trace.
    pub header: FrameHeader,
    /// Complex samples per chirp and receiver.
    pub samples_per_chirp: u16,
    /// Receivers per chirp.
    pub rx_channels: u16,
    /// Chirps per loop (TDM transmitters).
    pub tx_channels: u16,
    /// Loops per frame.
    pub loops: u16,
    /// 1 when every byte of the frame arrived, 0 otherwise.
    pub complete: u32,
    /// Bytes of the frame that never arrived (their samples read as 0).
    pub missing_bytes: u32,
    /// Stream counters at the time of this frame.
    pub stats: CubeStreamStats,
    /// Samples; the first [`RadarCubeFrame::sample_count`] are the frame.
    pub samples: [IqSample; MAX_CUBE_SAMPLES],
}

impl RadarCubeFrame {
    /// Number of meaningful samples (the product of the dimensions, capped
    /// at the capacity).
    pub fn sample_count(&self) -> usize {
        (usize::from(self.samples_per_chirp)
            * usize::from(self.rx_channels)
            * usize::from(self.tx_channels)
            * usize::from(self.loops))
        .min(MAX_CUBE_SAMPLES)
    }

    /// Bytes of a frame of `sample_count` samples up to the end of its
    /// used samples: what the copying transport sends
    /// ([`Payload::wire_len`]).
    pub const fn wire_bytes(sample_count: usize) -> usize {
        core::mem::offset_of!(RadarCubeFrame, samples) + sample_count * size_of::<IqSample>()
    }

    /// The frame's samples.
    pub fn samples(&self) -> &[IqSample] {
        &self.samples[..self.sample_count()]
    }

    /// The frame's dimensions as a validated layout, if they form one.
    pub fn layout(&self) -> Option<RawFrameLayout> {
        RawFrameLayout::new(
            usize::from(self.samples_per_chirp),
            usize::from(self.rx_channels),
            usize::from(self.tx_channels),
            usize::from(self.loops),
        )
        .ok()
    }

    /// Writes the dimensions of `layout` (already checked by
    /// [`check_cube_capacity`]).
    pub fn set_layout(&mut self, layout: CubeCapacity) {
        let layout = layout.layout();
        // The capacity check bounds every dimension far below u16::MAX.
        self.samples_per_chirp = layout.samples_per_chirp() as u16;
        self.rx_channels = layout.rx_channels() as u16;
        self.tx_channels = layout.tx_channels() as u16;
        self.loops = layout.loops() as u16;
    }

    /// Whether every byte of the frame arrived.
    pub fn is_complete(&self) -> bool {
        self.complete != 0
    }
}

impl_payload!(RadarCubeFrame, version 1, topic "radar/cube", buffer 4,
    wire_len |frame| RadarCubeFrame::wire_bytes(frame.sample_count()));

/// One point of the chip's own point cloud (TLV type 1), in the chip frame
/// (x along the antenna array, y along the boresight; conventions §1).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.RadarPoint")]
pub struct RadarPoint {
    /// x in metres.
    pub x_m: f32,
    /// y in metres.
    pub y_m: f32,
    /// z in metres.
    pub z_m: f32,
    /// Radial velocity in m/s; NaN when the firmware does not report it
    /// (SDK 2.x reports a Doppler index instead).
    pub velocity_mps: f32,
    /// SNR in dB from the side-info TLV; NaN when absent.
    pub snr_db: f32,
}

/// Counters of the UART stream up to and including this frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.UartStreamStats")]
pub struct UartStreamStats {
    /// Bytes read from the data port.
    pub bytes_in: u64,
    /// Bytes that belonged to no decoded frame (garbage, resynchronisation).
    pub skipped_bytes: u64,
    /// Frames that began with the magic word but were rejected.
    pub malformed_frames: u64,
    /// Frames whose device frame number skipped ahead (lost on the wire).
    pub frames_lost: u64,
    /// Frames whose device frame number no plausible jump explains
    /// (backwards, or further ahead than the time since the last frame):
    /// kept with the next frame index, not counted as lost.
    pub frame_number_glitches: u64,
    /// Frames dropped for repeating the previous frame's number.
    pub duplicate_frames: u64,
    /// Reconnections of the device since start-up.
    pub reconnects: u64,
}

/// One point-cloud frame decoded from the IWR1642's UART data port.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.PointCloudFrame")]
pub struct PointCloudFrame {
    /// Sequence, times and latency trace.
    pub header: FrameHeader,
    /// The firmware's SDK version word.
    pub sdk_version: u32,
    /// The chip's platform word (0xA1642).
    pub platform: u32,
    /// Number of meaningful entries of `points`.
    pub point_count: u32,
    /// Points the frame carried beyond [`MAX_POINTS`].
    pub points_dropped: u32,
    /// The frameNumber of the device's TLV header (the system's own,
    /// forward-only index is [`FrameHeader::frame_index`]).
    pub device_frame_number: u64,
    /// Stream counters at the time of this frame.
    pub stats: UartStreamStats,
    /// Points; the first `point_count` are the frame.
    pub points: [RadarPoint; MAX_POINTS],
}

impl PointCloudFrame {
    /// The frame's points.
    pub fn points(&self) -> &[RadarPoint] {
        &self.points[..(self.point_count as usize).min(MAX_POINTS)]
    }
}

impl_payload!(PointCloudFrame, version 2, topic "radar/points", buffer 4,
    wire_len |frame| core::mem::offset_of!(PointCloudFrame, points)
        + size_of_val(frame.points()));

/// Counters of an IMU stream up to and including this sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.ImuStreamStats")]
pub struct ImuStreamStats {
    /// Bytes read from the serial port.
    pub bytes_in: u64,
    /// Bytes skipped while resynchronising on the packet start.
    pub skipped_bytes: u64,
    /// Packets dropped for a wrong checksum.
    pub checksum_errors: u64,
    /// Reconnections of the device since start-up.
    pub reconnects: u64,
}

/// [`ImuSample::gait_phase`] code: the foot is on the ground.
pub const GAIT_STANCE: u32 = 0;
/// [`ImuSample::gait_phase`] code: the leg swings forward.
pub const GAIT_SWING: u32 = 1;

/// One IMU sample in the sensor frame (conventions §1, §3.4).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.ImuSample")]
pub struct ImuSample {
    /// Sequence, times and latency trace (acquisition, reader publish, ...).
    pub header: FrameHeader,
    /// Specific force, m/s², sensor frame (x forward, y left, z up).
    pub accel_mps2: [f32; 3],
    /// Angular rate, rad/s, right-handed about the sensor axes.
    pub gyro_radps: [f32; 3],
    /// The sensor's own orientation estimate (roll, pitch, yaw about x, y, z
    /// of the sensor frame), rad; NaN for sources that have none (csv, sim).
    pub angle_rad: [f32; 3],
    /// γ, the boresight's inclination above the horizontal (positive
    /// nose-up), rad, from the reader's inclination filter.
    pub gamma_rad: f32,
    /// dγ/dt with the gyro bias removed, rad/s: the tibia's angular rate.
    pub gamma_rate_radps: f32,
    /// A [`GAIT_STANCE`] or [`GAIT_SWING`] code.
    pub gait_phase: u32,
    /// Stream counters at the time of this sample.
    pub stats: ImuStreamStats,
}

// Subscriber buffer: 200 Hz against a 10 Hz consumer, plus stalls of tens of milliseconds.
impl_payload!(ImuSample, version 1, topic "imu/samples", buffer 64);

/// A raw frame layout checked against [`MAX_CUBE_SAMPLES`] at start-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CubeCapacity(RawFrameLayout);

impl CubeCapacity {
    /// The checked layout.
    pub fn layout(self) -> RawFrameLayout {
        self.0
    }
}

/// Why a configuration does not fit the compile-time capacities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum CapacityError {
    /// The radar profile's raw frame has more samples than a cube payload.
    #[error(
        "the radar profile's raw frame ({layout}, {samples} complex samples) exceeds the \
         cube payload capacity of {capacity} samples (dimrad_ipc::payload::MAX_CUBE_SAMPLES)"
    )]
    CubeTooLarge {
        /// The profile's frame layout.
        layout: RawFrameLayout,
        /// Its complex samples.
        samples: usize,
        /// [`MAX_CUBE_SAMPLES`].
        capacity: usize,
    },
    /// More points per frame were requested than a point-cloud payload holds.
    #[error(
        "{requested} points per frame requested, but a point-cloud payload holds at most \
         {capacity} (dimrad_ipc::payload::MAX_POINTS)"
    )]
    TooManyPoints {
        /// The requested maximum.
        requested: usize,
        /// [`MAX_POINTS`].
        capacity: usize,
    },
}

/// Checks at start-up that frames of `layout` fit a [`RadarCubeFrame`].
pub fn check_cube_capacity(layout: RawFrameLayout) -> Result<CubeCapacity, CapacityError> {
    let samples = layout.complex_samples_per_frame();
    if samples > MAX_CUBE_SAMPLES {
        return Err(CapacityError::CubeTooLarge {
            layout,
            samples,
            capacity: MAX_CUBE_SAMPLES,
        });
    }
    Ok(CubeCapacity(layout))
}

/// Checks at start-up that `max_points` per frame fit a [`PointCloudFrame`].
pub fn check_point_capacity(max_points: usize) -> Result<usize, CapacityError> {
    if max_points > MAX_POINTS {
        return Err(CapacityError::TooManyPoints {
            requested: max_points,
            capacity: MAX_POINTS,
        });
    }
    Ok(max_points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_have_no_padding() {
        assert_eq!(core::mem::size_of::<FrameHeader>(), 4 + 4 + 8 * 3 + 48);
        assert_eq!(core::mem::size_of::<RadarPoint>(), 20);
        assert_eq!(
            core::mem::size_of::<ImuSample>(),
            core::mem::size_of::<FrameHeader>() + 48 + 32
        );
    }

    #[test]
    fn the_shipped_profile_fits_and_a_huge_one_is_refused() {
        let shipped = RawFrameLayout::new(144, 4, 2, 8).unwrap();
        assert_eq!(check_cube_capacity(shipped).unwrap().layout(), shipped);
        let huge = RawFrameLayout::new(1024, 4, 2, 16).unwrap();
        let error = check_cube_capacity(huge).unwrap_err();
        assert_eq!(
            error.to_string(),
            "the radar profile's raw frame (1024 samples × 4 RX × 32 chirps, 131072 complex \
             samples) exceeds the cube payload capacity of 32768 samples \
             (dimrad_ipc::payload::MAX_CUBE_SAMPLES)"
        );
        assert!(check_point_capacity(MAX_POINTS).is_ok());
        assert!(check_point_capacity(MAX_POINTS + 1).is_err());
    }

    #[test]
    fn iq_samples_view_as_complex() {
        let mut samples = [IqSample { re: 1, im: -2 }, IqSample { re: 3, im: 4 }];
        as_complex_mut(&mut samples)[1] = Complex::new(7, 8);
        assert_eq!(samples[1], IqSample { re: 7, im: 8 });
        assert_eq!(as_complex(&samples)[0], Complex::new(1, -2));
    }

    #[test]
    fn source_codes_round_trip() {
        for kind in [
            SourceKind::Device,
            SourceKind::Dca1000,
            SourceKind::Replay,
            SourceKind::Sim,
        ] {
            assert_eq!(SourceKind::from_code(kind as u32), Some(kind));
        }
        assert_eq!(SourceKind::from_code(0), None);
    }
}
