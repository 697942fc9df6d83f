//! How `dimrad monitor`, `dimrad run` and the bridge's JSON encoding show
//! stair events: a table row or one JSON line per event (docs/running.md,
//! "Event JSON").

use dimrad_ipc::events::{DeadlineReport, LatencyStats, StairTargets};

use crate::{
    CornerMsg, ImuFault, RadarFault, Stage, StairDimensionsMsg, StairEvent, StairStatus,
    TrackStatus, GAIT_STANCE, GAIT_SWING,
};
use serde::Serialize;

#[derive(Serialize)]
struct DimensionsJson {
    depth_cm: f32,
    height_cm: f32,
}

#[derive(Serialize)]
struct CornerJson {
    range_m: f32,
    elevation_deg: f32,
    x_m: f32,
    y_m: f32,
    power_db: f32,
}

#[derive(Serialize)]
struct CornersJson {
    lower: CornerJson,
    upper: CornerJson,
}

#[derive(Serialize)]
struct LatencyJson {
    reader_us: Option<f64>,
    transport_us: Option<f64>,
    dsp_us: Option<f64>,
    publish_us: Option<f64>,
    delivery_us: Option<f64>,
    end_to_end_us: Option<f64>,
}

/// One event as a JSON line; the keys shared with `dimrad replay --json`
/// (conventions §4.1) carry the same numbers.
#[derive(Serialize)]
struct EventJson {
    frame: u64,
    t_s: f64,
    status: &'static str,
    gait_phase: &'static str,
    gamma_deg: Option<f32>,
    radar_height_cm: Option<f32>,
    initial: Option<DimensionsJson>,
    enhanced: Option<DimensionsJson>,
    fused: Option<DimensionsJson>,
    corners: Option<CornersJson>,
    distance_to_riser_m: Option<f32>,
    staircase: Option<DimensionsJson>,
    staircase_distance_m: Option<f32>,
    staircase_risers: u32,
    track_status: &'static str,
    track_frames: u32,
    depth_sigma_cm: Option<f32>,
    height_sigma_cm: Option<f32>,
    distance_sigma_m: Option<f32>,
    targets: u32,
    imu_fault: Option<&'static str>,
    radar_missing_bytes: u32,
    radar_fault: Option<&'static str>,
    latency: LatencyJson,
}

fn finite(value: f32) -> Option<f32> {
    value.is_finite().then_some(value)
}

fn dimensions(msg: &StairDimensionsMsg) -> Option<DimensionsJson> {
    msg.get().map(|(depth_cm, height_cm)| DimensionsJson {
        depth_cm,
        height_cm,
    })
}

fn corner(msg: &CornerMsg) -> CornerJson {
    CornerJson {
        range_m: msg.range_m,
        elevation_deg: msg.elevation_rad.to_degrees(),
        x_m: msg.x_m,
        y_m: msg.y_m,
        power_db: msg.power_db,
    }
}

/// The status's name ("unknown" for a code this build does not know).
pub fn status_name(event: &StairEvent) -> &'static str {
    event.stair_status().map_or("unknown", StairStatus::name)
}

/// The track status's name ("unknown" for a code this build does not know).
pub fn track_name(event: &StairEvent) -> &'static str {
    event.track().map_or("unknown", TrackStatus::name)
}

/// The gait phase's name.
pub fn phase_name(event: &StairEvent) -> &'static str {
    match event.gait_phase {
        GAIT_STANCE => "stance",
        GAIT_SWING => "swing",
        _ => "unknown",
    }
}

fn hop_us(event: &StairEvent, from: Stage, to: Stage) -> Option<f64> {
    event
        .header
        .trace
        .between_ns(from, to)
        .map(|ns| ns as f64 / 1e3)
}

/// The event as one JSON line.
pub fn event_json(event: &StairEvent) -> String {
    let json = EventJson {
        frame: event.header.frame_index,
        t_s: event.t_s,
        status: status_name(event),
        gait_phase: phase_name(event),
        gamma_deg: finite(event.gamma_rad).map(f32::to_degrees),
        radar_height_cm: finite(event.radar_height_cm),
        initial: dimensions(&event.initial),
        enhanced: dimensions(&event.enhanced),
        fused: dimensions(&event.fused),
        corners: (event.corners_valid != 0).then(|| CornersJson {
            lower: corner(&event.lower),
            upper: corner(&event.upper),
        }),
        distance_to_riser_m: finite(event.distance_to_riser_m),
        staircase: dimensions(&event.staircase),
        staircase_distance_m: finite(event.staircase_distance_m),
        staircase_risers: event.staircase_risers,
        track_status: track_name(event),
        track_frames: event.track_frames,
        depth_sigma_cm: finite(event.depth_sigma_cm),
        height_sigma_cm: finite(event.height_sigma_cm),
        distance_sigma_m: finite(event.distance_sigma_m),
        targets: event.target_count,
        imu_fault: match ImuFault::from_code(event.imu_fault) {
            Some(ImuFault::None) => None,
            Some(fault) => Some(fault.name()),
            None => Some("unknown"),
        },
        radar_missing_bytes: event.radar_missing_bytes,
        radar_fault: match RadarFault::from_code(event.radar_fault) {
            Some(RadarFault::None) => None,
            Some(fault) => Some(fault.name()),
            None => Some("unknown"),
        },
        latency: LatencyJson {
            reader_us: hop_us(event, Stage::AcquisitionComplete, Stage::ReaderPublish),
            transport_us: hop_us(event, Stage::ReaderPublish, Stage::WorkerReceive),
            dsp_us: hop_us(event, Stage::WorkerReceive, Stage::DspDone),
            publish_us: hop_us(event, Stage::DspDone, Stage::EventPublish),
            delivery_us: hop_us(event, Stage::EventPublish, Stage::ConsumerReceive),
            end_to_end_us: hop_us(event, Stage::AcquisitionComplete, Stage::ConsumerReceive),
        },
    };
    // Plain numbers, strings and options only: serialisation cannot fail.
    serde_json::to_string(&json).unwrap_or_default()
}

/// The table's header line.
pub fn table_header() -> String {
    format!(
        "{:>6} {:>7} {:<14} {:<7} {:>7} {:>13}  {:>13}  {:>13}  {:>13}  {:>11} {:>7} {:>5} {:<12} {:>9}",
        "frame",
        "t_s",
        "status",
        "phase",
        "γ",
        "initial d h",
        "enhanced d h",
        "staircase d h",
        "fused d h",
        "σ d h",
        "riser",
        "σ m",
        "track",
        "e2e ms"
    )
}

fn dimensions_cell(msg: &StairDimensionsMsg) -> String {
    msg.get().map_or_else(
        || format!("{:>13}", "—"),
        |(d, h)| format!("{d:>6.1} {h:>6.1}"),
    )
}

fn sigma_cell(event: &StairEvent) -> String {
    match (finite(event.depth_sigma_cm), finite(event.height_sigma_cm)) {
        (Some(d), Some(h)) => format!("{d:>5.1} {h:>5.1}"),
        _ => format!("{:>11}", "—"),
    }
}

fn optional_cell(value: Option<f64>, width: usize, decimals: usize) -> String {
    value.map_or_else(
        || format!("{:>width$}", "—"),
        |v| format!("{v:>width$.decimals$}"),
    )
}

/// The event as one table row.
pub fn table_row(event: &StairEvent) -> String {
    let gamma = finite(event.gamma_rad).map(|g| f64::from(g.to_degrees()));
    format!(
        "{:>6} {:>7.2} {:<14} {:<7} {} {}  {}  {}  {}  {} {} {} {:<12} {}",
        event.header.frame_index,
        event.t_s,
        status_name(event),
        phase_name(event),
        optional_cell(gamma, 7, 1),
        dimensions_cell(&event.initial),
        dimensions_cell(&event.enhanced),
        dimensions_cell(&event.staircase),
        dimensions_cell(&event.fused),
        sigma_cell(event),
        optional_cell(finite(event.distance_to_riser_m).map(f64::from), 7, 2),
        optional_cell(finite(event.distance_sigma_m).map(f64::from), 5, 2),
        track_name(event),
        optional_cell(
            hop_us(event, Stage::AcquisitionComplete, Stage::ConsumerReceive).map(|us| us / 1e3),
            9,
            2
        ),
    )
}

/// Percentiles of one latency, µs: the JSON of a deadline report's
/// statistics and of the bench's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatencyStatsUs {
    /// Samples recorded.
    pub count: u64,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
}

impl From<&LatencyStats> for LatencyStatsUs {
    fn from(stats: &LatencyStats) -> Self {
        let us = |ns: u64| ns as f64 / 1e3;
        Self {
            count: stats.count,
            p50_us: us(stats.p50_ns),
            p99_us: us(stats.p99_ns),
            p999_us: us(stats.p999_ns),
            max_us: us(stats.max_ns),
        }
    }
}

#[derive(Serialize)]
struct HopJson {
    from: &'static str,
    to: &'static str,
    #[serde(flatten)]
    stats: LatencyStatsUs,
}

#[derive(Serialize)]
struct DeadlineReportJson {
    report: u64,
    window_s: f64,
    frames_seen: u64,
    frames_dropped: u64,
    misses_over_budget: u64,
    misses_gap: u64,
    misses_silent: u64,
    hops: Vec<HopJson>,
    end_to_end: LatencyStatsUs,
}

/// The deadline monitor's report as one JSON line (the bridge's `json`
/// encoding).
pub fn deadline_report_json(report: &DeadlineReport) -> String {
    let hops = Stage::ALL
        .windows(2)
        .zip(&report.hops)
        .map(|(stages, stats)| HopJson {
            from: stages[0].name(),
            to: stages[1].name(),
            stats: LatencyStatsUs::from(stats),
        })
        .collect();
    let json = DeadlineReportJson {
        report: report.header.sequence,
        window_s: report.window_ns as f64 / 1e9,
        frames_seen: report.frames_seen,
        frames_dropped: report.frames_dropped,
        misses_over_budget: report.misses_over_budget,
        misses_gap: report.misses_gap,
        misses_silent: report.misses_silent,
        hops,
        end_to_end: LatencyStatsUs::from(&report.end_to_end),
    };
    serde_json::to_string(&json).unwrap_or_default()
}

/// One target as JSON (conventions §4.4): metres, degrees (chip frame
/// θ), dB; shared by the bridge's target lists and `dimrad dsp`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetJson {
    /// Range, m.
    pub range_m: f32,
    /// Angle in the chip's frame, degrees.
    pub angle_deg: f32,
    /// Peak power, dB.
    pub power_db: f32,
    /// Signal-to-noise ratio, dB.
    pub snr_db: f32,
}

impl TargetJson {
    /// From a target's range, angle in radians, power and SNR.
    pub fn new(range_m: f32, angle_rad: f32, power_db: f32, snr_db: f32) -> Self {
        Self {
            range_m,
            angle_deg: angle_rad.to_degrees(),
            power_db,
            snr_db,
        }
    }
}

#[derive(Serialize)]
struct TargetsJson {
    frame: u64,
    targets: Vec<TargetJson>,
    targets_dropped: u32,
}

/// A frame's target list as one JSON line (the bridge's `json` encoding).
pub fn targets_json(targets: &StairTargets) -> String {
    let json = TargetsJson {
        frame: targets.header.frame_index,
        targets: targets
            .targets()
            .iter()
            .map(|target| {
                TargetJson::new(
                    target.range_m,
                    target.angle_rad,
                    target.power_db,
                    target.snr_db,
                )
            })
            .collect(),
        targets_dropped: targets.targets_dropped,
    };
    serde_json::to_string(&json).unwrap_or_default()
}
