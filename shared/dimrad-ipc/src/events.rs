//! The payloads of the running system's outputs: one [`StairEvent`] per
//! radar frame (what consumers such as a prosthesis controller read), the
//! frame's target list for diagnostics ([`StairTargets`]), and the deadline
//! monitor's [`DeadlineMiss`] and once-a-second [`DeadlineReport`].
//!
//! Like every payload they are `#[repr(C)]`, integers and floats only, with
//! no padding (the tests check the sizes), so that consumers in other
//! languages can mirror them field by field (docs/running.md, "Python").
//! A value that does not exist is NaN with its `valid` flag 0.
//!
//! ```
//! use dimrad_ipc::events::{StairEvent, StairStatus, TrackStatus};
//!
//! let event = StairEvent::EMPTY;
//! assert_eq!(StairStatus::from_code(event.status), Some(StairStatus::NoStairs));
//! assert!(event.initial.get().is_none());
//! assert_eq!(core::mem::size_of::<StairEvent>(), 272);
//! assert_eq!(TrackStatus::from_code(event.track_status), Some(TrackStatus::None));
//! ```

use crate::code::code_enum;
use crate::payload::impl_payload;
use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::*;

use crate::payload::{FrameHeader, Payload};
use crate::trace::{LatencyTrace, STAGE_COUNT};

/// [`StairEvent::gait_phase`] code when the IMU gave no phase (sensor fault).
pub const GAIT_UNKNOWN: u32 = 2;
/// Most targets a [`StairTargets`] message holds.
pub const MAX_EVENT_TARGETS: usize = 64;
/// [`DeadlineMiss::stage`] value for the end-to-end budget.
pub const END_TO_END: u32 = 255;
/// Hops of the latency trace: stage i−1 → stage i for i = 1 … 5.
pub const HOP_COUNT: usize = STAGE_COUNT - 1;

code_enum! {
    /// What a frame says about the way ahead ([`StairEvent::status`]).
    pub enum StairStatus {
        /// No corner pair in this frame and no estimate from earlier frames.
        NoStairs = 0 => "no_stairs",
        /// A corner pair within the standards, in a frame taken in stance.
        Stairs = 1 => "stairs",
        /// Numbers of lesser weight: a corner pair seen in swing (the static
        /// stairs leave the zero-Doppler bin), or no pair in this frame but a
        /// fused estimate from earlier frames of the approach.
        LowConfidence = 2 => "low_confidence",
        /// No inclination at the frame's time (IMU missing or stale) or an
        /// incomplete radar frame: nothing was computed.
        SensorFault = 3 => "sensor_fault",
    }
}

code_enum! {
    /// Where the event's tracked numbers (`fused`, `distance_to_riser_m` and
    /// the σ) come from ([`StairEvent::track_status`]).
    pub enum TrackStatus {
        /// No staircase is tracked: the tracked numbers are NaN.
        None = 0 => "none",
        /// This frame measured the staircase (its fit entered the track).
        Measured = 1 => "measured",
        /// Tracked only: this frame did not measure it; the distance is a
        /// prediction and its σ grows with every such frame.
        TrackedOnly = 2 => "tracked_only",
    }
}

code_enum! {
    /// Why a frame had no inclination ([`StairEvent::imu_fault`]).
    pub enum ImuFault {
        /// γ was found.
        None = 0 => "none",
        /// No IMU sample had arrived yet.
        NoData = 1 => "no_data",
        /// The newest IMU sample was too old.
        Stale = 2 => "stale",
        /// The frame lies before the IMU history kept.
        BeforeHistory = 3 => "before_history",
    }
}

code_enum! {
    /// Why a radar frame could not enter the DSP chain ([`StairEvent::radar_fault`]).
    pub enum RadarFault {
        /// The frame was whole and of the worker's profile.
        None = 0 => "none",
        /// Bytes of the frame never arrived (`radar_missing_bytes`).
        Incomplete = 1 => "incomplete",
        /// The frame's dimensions (samples, channels, loops) are not those of
        /// the worker's radar configuration: the sensor and the worker are
        /// configured differently, so its samples would be misread.
        LayoutMismatch = 2 => "layout_mismatch",
    }
}

/// A depth and height in cm with a validity flag.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.StairDimensionsMsg")]
pub struct StairDimensionsMsg {
    /// Step depth (going), cm; NaN when not valid.
    pub depth_cm: f32,
    /// Step height (rise), cm; NaN when not valid.
    pub height_cm: f32,
    /// 1 when the numbers exist, 0 otherwise.
    pub valid: u32,
}

impl StairDimensionsMsg {
    /// No estimate.
    pub const NONE: Self = Self {
        depth_cm: f32::NAN,
        height_cm: f32::NAN,
        valid: 0,
    };

    /// An estimate of `depth_cm` × `height_cm`.
    pub fn new(depth_cm: f32, height_cm: f32) -> Self {
        Self {
            depth_cm,
            height_cm,
            valid: 1,
        }
    }

    /// `(depth_cm, height_cm)` when valid.
    pub fn get(&self) -> Option<(f32, f32)> {
        (self.valid != 0).then_some((self.depth_cm, self.height_cm))
    }
}

/// A stair corner placed with the frame's γ (conventions §1).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.CornerMsg")]
pub struct CornerMsg {
    /// Distance from the radar, m.
    pub range_m: f32,
    /// True elevation θᵗ = γ + θ, rad (positive above the horizontal).
    pub elevation_rad: f32,
    /// Horizontal distance ahead of the radar, m.
    pub x_m: f32,
    /// Height relative to the radar, m (negative below it).
    pub y_m: f32,
    /// Received power, dB.
    pub power_db: f32,
}

impl CornerMsg {
    /// No corner (all NaN).
    pub const NONE: Self = Self {
        range_m: f32::NAN,
        elevation_rad: f32::NAN,
        x_m: f32::NAN,
        y_m: f32::NAN,
        power_db: f32::NAN,
    };
}

/// One radar frame's stair event: what the DSP worker made of the frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.StairEvent")]
pub struct StairEvent {
    /// `sequence`: the worker's event counter; `source`, `frame_index` and
    /// `t_ns`: the radar frame's; `trace`: the radar frame's stamps plus
    /// WorkerReceive, DspDone and EventPublish.
    pub header: FrameHeader,
    /// The radar frame's sequence number at its reader.
    pub radar_sequence: u64,
    /// The radar's frame period, ns (the deadline monitor's silence limit
    /// is 1.5 of them).
    pub frame_period_ns: u64,
    /// Acquisition time in s since the clock origin: the `t_s` of
    /// `dimrad replay` for a replayed recording.
    pub t_s: f64,
    /// A [`StairStatus`] code.
    pub status: u32,
    /// Gait phase at acquisition: `GAIT_STANCE`, `GAIT_SWING` or [`GAIT_UNKNOWN`].
    pub gait_phase: u32,
    /// An [`ImuFault`] code.
    pub imu_fault: u32,
    /// 1 when `lower` and `upper` hold this frame's corner pair.
    pub corners_valid: u32,
    /// γ at acquisition, rad (NaN without IMU).
    pub gamma_rad: f32,
    /// dγ/dt at acquisition, rad/s (NaN without IMU).
    pub gamma_rate_radps: f32,
    /// Radar height h_r at this γ, cm (NaN without IMU).
    pub radar_height_cm: f32,
    /// Horizontal distance to the first riser from the tracked staircase,
    /// m (NaN without a track).
    pub distance_to_riser_m: f32,
    /// Targets the frame had (the list is on `stairs/targets`).
    pub target_count: u32,
    /// Targets that did not fit the DSP's target list.
    pub targets_dropped: u32,
    /// Depth and height from the corner pair's geometry.
    pub initial: StairDimensionsMsg,
    /// The network-corrected estimate (not valid without a model).
    pub enhanced: StairDimensionsMsg,
    /// The tracked staircase's depth and height after this frame.
    pub fused: StairDimensionsMsg,
    /// The nearer, lower corner c₁.
    pub lower: CornerMsg,
    /// The next corner up, c₂.
    pub upper: CornerMsg,
    /// Bytes of the radar frame that never arrived (0: complete).
    pub radar_missing_bytes: u32,
    /// A [`RadarFault`] code: why the frame gave no estimate on the radar's
    /// side (with status `sensor_fault`).
    pub radar_fault: u32,
    /// Depth and height of the staircase model fitted to this frame.
    pub staircase: StairDimensionsMsg,
    /// Horizontal distance to the first riser of this frame's fit, m.
    pub staircase_distance_m: f32,
    /// Risers this frame's fit saw (0 without a fit).
    pub staircase_risers: u32,
    /// A [`TrackStatus`] code.
    pub track_status: u32,
    /// Frames that entered the track.
    pub track_frames: u32,
    /// σ of `fused.depth_cm`, cm (NaN without a track).
    pub depth_sigma_cm: f32,
    /// σ of `fused.height_cm`, cm (NaN without a track).
    pub height_sigma_cm: f32,
    /// σ of `distance_to_riser_m`, m (NaN without a track).
    pub distance_sigma_m: f32,
    /// Always 0: makes the size a multiple of 8 without implicit padding,
    /// so that mirrors in other languages see every byte as a field.
    pub reserved: u32,
}

impl StairEvent {
    /// An event of a frame with nothing in it.
    pub const EMPTY: Self = Self {
        header: FrameHeader {
            layout_version: <Self as Payload>::LAYOUT_VERSION,
            source: 0,
            sequence: 0,
            frame_index: 0,
            t_ns: 0,
            trace: LatencyTrace::EMPTY,
        },
        radar_sequence: 0,
        frame_period_ns: 0,
        t_s: 0.0,
        status: StairStatus::NoStairs as u32,
        gait_phase: GAIT_UNKNOWN,
        imu_fault: ImuFault::None as u32,
        corners_valid: 0,
        gamma_rad: f32::NAN,
        gamma_rate_radps: f32::NAN,
        radar_height_cm: f32::NAN,
        distance_to_riser_m: f32::NAN,
        target_count: 0,
        targets_dropped: 0,
        initial: StairDimensionsMsg::NONE,
        enhanced: StairDimensionsMsg::NONE,
        fused: StairDimensionsMsg::NONE,
        lower: CornerMsg::NONE,
        upper: CornerMsg::NONE,
        radar_missing_bytes: 0,
        radar_fault: RadarFault::None as u32,
        staircase: StairDimensionsMsg::NONE,
        staircase_distance_m: f32::NAN,
        staircase_risers: 0,
        track_status: TrackStatus::None as u32,
        track_frames: 0,
        depth_sigma_cm: f32::NAN,
        height_sigma_cm: f32::NAN,
        distance_sigma_m: f32::NAN,
        reserved: 0,
    };

    /// The status, if the code is known.
    pub fn stair_status(&self) -> Option<StairStatus> {
        StairStatus::from_code(self.status)
    }

    /// The track status, if the code is known.
    pub fn track(&self) -> Option<TrackStatus> {
        TrackStatus::from_code(self.track_status)
    }
}

// Subscriber buffer: 1.6 s at 10 Hz: a consumer that stalls that long loses the oldest.
impl_payload!(StairEvent, version 2, topic "stairs/events", buffer 16);

/// One target of [`StairTargets`], in the chip frame (θ before the IMU
/// correction).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.TargetMsg")]
pub struct TargetMsg {
    /// Range, m.
    pub range_m: f32,
    /// Angle of arrival θ, rad.
    pub angle_rad: f32,
    /// Power, dB.
    pub power_db: f32,
    /// SNR, dB.
    pub snr_db: f32,
}

/// The target list of one frame (diagnostics), strongest first.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.StairTargets")]
pub struct StairTargets {
    /// As the frame's [`StairEvent::header`] (own sequence).
    pub header: FrameHeader,
    /// Meaningful entries of `targets`.
    pub target_count: u32,
    /// Targets beyond [`MAX_EVENT_TARGETS`] or the DSP's list.
    pub targets_dropped: u32,
    /// Targets; the first `target_count` are the frame's.
    pub targets: [TargetMsg; MAX_EVENT_TARGETS],
}

impl StairTargets {
    /// The frame's targets.
    pub fn targets(&self) -> &[TargetMsg] {
        &self.targets[..(self.target_count as usize).min(MAX_EVENT_TARGETS)]
    }
}

impl_payload!(StairTargets, version 1, topic "stairs/targets", buffer 4);

code_enum! {
    /// What kind of deadline miss a [`DeadlineMiss`] reports.
    pub enum MissKind {
        /// A stage or the whole chain took longer than its budget.
        OverBudget = 1 => "over_budget",
        /// Radar frames are missing between two events (frame index gap).
        SequenceGap = 2 => "sequence_gap",
        /// No event within 1.5 frame periods.
        SilentProducer = 3 => "silent_producer",
    }
}

/// One deadline miss, published by the deadline monitor.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.DeadlineMiss")]
pub struct DeadlineMiss {
    /// `sequence`: the monitor's miss counter; `frame_index`: the radar
    /// frame concerned (the first missing one for a gap, the last one seen
    /// for silence); `t_ns`: when the miss was detected (CLOCK_MONOTONIC);
    /// `trace`: the event's trace (over budget), else empty.
    pub header: FrameHeader,
    /// A [`MissKind`] code.
    pub kind: u32,
    /// The gait phase whose budget applied (over budget), else the last one seen.
    pub gait_phase: u32,
    /// The `Stage` that ended the hop over budget, or [`END_TO_END`].
    pub stage: u32,
    /// Frames missing (gap), else 0.
    pub frames_missing: u32,
    /// The hop's latency (over budget) or the silence so far (silent), ns.
    pub latency_ns: u64,
    /// The budget exceeded (over budget) or the silence limit (silent), ns.
    pub budget_ns: u64,
}

impl_payload!(DeadlineMiss, version 1, topic "deadline/misses", buffer 16);

/// Latency percentiles of one hop over one report window, ns.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.LatencyStats")]
pub struct LatencyStats {
    /// Frames measured.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest.
    pub max_ns: u64,
}

/// The deadline monitor's once-a-second report.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.DeadlineReport")]
pub struct DeadlineReport {
    /// `sequence`: the report counter; `t_ns`: the end of the window.
    pub header: FrameHeader,
    /// Length of the window, ns.
    pub window_ns: u64,
    /// Events received since start-up.
    pub frames_seen: u64,
    /// Radar frames that never became events (gaps) since start-up.
    pub frames_dropped: u64,
    /// Over-budget misses since start-up.
    pub misses_over_budget: u64,
    /// Gap misses since start-up.
    pub misses_gap: u64,
    /// Silence misses since start-up.
    pub misses_silent: u64,
    /// Per hop in this window: `hops[i]` is stage i → stage i+1.
    pub hops: [LatencyStats; HOP_COUNT],
    /// AcquisitionComplete → ConsumerReceive in this window.
    pub end_to_end: LatencyStats,
}

impl_payload!(DeadlineReport, version 1, topic "deadline/report", buffer 4);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::size_of;

    #[test]
    fn payloads_have_no_padding() {
        assert_eq!(size_of::<StairDimensionsMsg>(), 12);
        assert_eq!(size_of::<CornerMsg>(), 20);
        assert_eq!(
            size_of::<StairEvent>(),
            size_of::<FrameHeader>() + 3 * 8 + 10 * 4 + 4 * 12 + 2 * 20 + 4 + 7 * 4 + 2 * 4
        );
        assert_eq!(
            size_of::<StairTargets>(),
            size_of::<FrameHeader>() + 8 + 16 * MAX_EVENT_TARGETS
        );
        assert_eq!(
            size_of::<DeadlineMiss>(),
            size_of::<FrameHeader>() + 16 + 16
        );
        assert_eq!(
            size_of::<DeadlineReport>(),
            size_of::<FrameHeader>() + 6 * 8 + 40 * (HOP_COUNT + 1)
        );
    }

    #[test]
    fn codes_round_trip() {
        for status in [
            StairStatus::NoStairs,
            StairStatus::Stairs,
            StairStatus::LowConfidence,
            StairStatus::SensorFault,
        ] {
            assert_eq!(StairStatus::from_code(status as u32), Some(status));
        }
        for kind in [
            MissKind::OverBudget,
            MissKind::SequenceGap,
            MissKind::SilentProducer,
        ] {
            assert_eq!(MissKind::from_code(kind as u32), Some(kind));
        }
        for track in [
            TrackStatus::None,
            TrackStatus::Measured,
            TrackStatus::TrackedOnly,
        ] {
            assert_eq!(TrackStatus::from_code(track as u32), Some(track));
        }
        assert_eq!(TrackStatus::from_code(3), None);
        for fault in [
            ImuFault::None,
            ImuFault::NoData,
            ImuFault::Stale,
            ImuFault::BeforeHistory,
        ] {
            assert_eq!(ImuFault::from_code(fault as u32), Some(fault));
        }
        for fault in [
            RadarFault::None,
            RadarFault::Incomplete,
            RadarFault::LayoutMismatch,
        ] {
            assert_eq!(RadarFault::from_code(fault as u32), Some(fault));
        }
        assert_eq!(StairStatus::from_code(9), None);
    }
}
