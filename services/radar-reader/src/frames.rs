//! Filling the shared-memory payloads from decoded device data: one writer
//! per payload, shared by the live and the replay sources.

use dimrad_core::dca1000::decode_samples_into;
use dimrad_core::tlv::UartFrame;
use dimrad_ipc::payload::{
    as_complex_mut, CubeCapacity, CubeStreamStats, PointCloudFrame, RadarCubeFrame, RadarPoint,
    SourceKind, UartStreamStats, MAX_POINTS,
};
use dimrad_ipc::trace::Stage;
use num_complex::Complex;

/// Where and when a frame was acquired.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameMeta {
    pub source: SourceKind,
    pub frame_index: u64,
    /// Acquisition time on the sensor clock.
    pub t_ns: u64,
    /// CLOCK_MONOTONIC when the frame was complete (or due, for replays).
    pub acquisition_complete_ns: u64,
}

fn fill_header(header: &mut dimrad_ipc::payload::FrameHeader, meta: &FrameMeta) {
    header.source = meta.source as u32;
    header.frame_index = meta.frame_index;
    header.t_ns = meta.t_ns;
    header
        .trace
        .stamp(Stage::AcquisitionComplete, meta.acquisition_complete_ns);
}

/// Writes a decoded UART frame into the loaned point-cloud payload.
pub(crate) fn fill_points(
    out: &mut PointCloudFrame,
    frame: &UartFrame,
    meta: &FrameMeta,
    stats: UartStreamStats,
) {
    fill_header(&mut out.header, meta);
    out.sdk_version = frame.header.version.to_word();
    out.platform = frame.header.platform;
    out.device_frame_number = u64::from(frame.header.frame_number);
    let kept = frame.points.len().min(MAX_POINTS);
    out.point_count = kept as u32;
    out.points_dropped = frame.points_dropped + (frame.points.len() - kept) as u32;
    out.stats = stats;
    for (slot, point) in out.points[..kept].iter_mut().zip(&frame.points) {
        *slot = RadarPoint {
            x_m: point.x_m,
            y_m: point.y_m,
            z_m: point.z_m,
            velocity_mps: point.velocity_mps.unwrap_or(f32::NAN),
            snr_db: point.snr_db.unwrap_or(f32::NAN),
        };
    }
}

/// Writes everything of a cube payload but its samples and completeness
/// (header, dimensions, stream counters) and returns the frame's sample
/// storage in the payload, `[chirp][rx][sample]`, for the caller to fill.
pub(crate) fn fill_cube_frame<'a>(
    out: &'a mut RadarCubeFrame,
    capacity: CubeCapacity,
    meta: &FrameMeta,
    stats: CubeStreamStats,
) -> &'a mut [Complex<i16>] {
    fill_header(&mut out.header, meta);
    out.set_layout(capacity);
    out.stats = stats;
    let samples = capacity.layout().complex_samples_per_frame();
    as_complex_mut(&mut out.samples[..samples])
}

/// Decodes one raw frame's bytes (`adc_data.bin` format) straight into the
/// loaned cube payload.
pub(crate) fn fill_cube(
    out: &mut RadarCubeFrame,
    capacity: CubeCapacity,
    bytes: &[u8],
    missing_bytes: usize,
    meta: &FrameMeta,
    stats: CubeStreamStats,
) {
    let samples = fill_cube_frame(out, capacity, meta, stats);
    let decoded = decode_samples_into(bytes, samples);
    // The callers hand over exactly one frame of the checked layout; should
    // that ever fail, the frame says so instead of claiming to be whole.
    let missing_bytes = if decoded.is_ok() {
        missing_bytes
    } else {
        bytes.len()
    };
    out.missing_bytes = u32::try_from(missing_bytes).unwrap_or(u32::MAX);
    out.complete = u32::from(missing_bytes == 0);
}
