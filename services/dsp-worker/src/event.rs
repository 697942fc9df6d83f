//! What the worker publishes for a frame: the stair event and the target
//! list, written in place into the loaned samples.

use dimrad_dimensioning::corners::Corner;
use dimrad_dimensioning::inclination::{GaitPhase, InclinationLookupError};
use dimrad_dimensioning::StairDimensions;
use dimrad_ipc::events::{
    CornerMsg, ImuFault, RadarFault, StairDimensionsMsg, StairEvent, StairStatus, StairTargets,
    TargetMsg, TrackStatus, MAX_EVENT_TARGETS,
};
use dimrad_ipc::payload::{FrameHeader, GAIT_STANCE, GAIT_SWING};
use dimrad_pipeline::FrameResult;

use crate::input::FrameFault;

/// What the worker knows of a frame besides the chain's result.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameFacts {
    /// The radar frame's header, its trace stamped up to DspDone.
    pub header: FrameHeader,
    /// Acquisition time since the clock origin, s.
    pub t_s: f64,
    /// The radar's frame period, ns.
    pub frame_period_ns: u64,
    /// Why the frame could not enter the chain, if it could not.
    pub fault: Option<FrameFault>,
}

fn dimensions(dimensions: Option<StairDimensions>) -> StairDimensionsMsg {
    dimensions.map_or(StairDimensionsMsg::NONE, |d| {
        StairDimensionsMsg::new(d.depth_cm, d.height_cm)
    })
}

fn corner(corner: &Corner) -> CornerMsg {
    CornerMsg {
        range_m: corner.range_m,
        elevation_rad: corner.elevation_rad,
        x_m: corner.x_m,
        y_m: corner.y_m,
        power_db: corner.power_db,
    }
}

fn imu_fault(error: &InclinationLookupError) -> ImuFault {
    match error {
        InclinationLookupError::NoData => ImuFault::NoData,
        InclinationLookupError::Stale { .. } => ImuFault::Stale,
        InclinationLookupError::BeforeHistory { .. } => ImuFault::BeforeHistory,
    }
}

/// Copies the header fields an event inherits from its radar frame (the
/// publisher sets the sequence and stamps EventPublish).
fn inherit(out: &mut FrameHeader, facts: &FrameFacts) {
    out.source = facts.header.source;
    out.frame_index = facts.header.frame_index;
    out.t_ns = facts.header.t_ns;
    out.trace = facts.header.trace;
}

/// Writes the event of a frame the chain processed (`result`), or of a
/// faulty frame it skipped (`None`).
pub(crate) fn fill_event(out: &mut StairEvent, facts: &FrameFacts, result: Option<&FrameResult>) {
    inherit(&mut out.header, facts);
    let header = out.header;
    *out = StairEvent {
        header,
        radar_sequence: facts.header.sequence,
        frame_period_ns: facts.frame_period_ns,
        t_s: facts.t_s,
        radar_missing_bytes: facts.fault.map_or(0, FrameFault::missing_bytes),
        radar_fault: facts.fault.map_or(RadarFault::None, FrameFault::code) as u32,
        ..StairEvent::EMPTY
    };
    let Some(result) = result else {
        out.status = StairStatus::SensorFault as u32;
        return;
    };
    out.target_count = result.targets.len() as u32;
    out.targets_dropped = result.targets_dropped as u32;
    let inclination = match &result.inclination {
        Ok(inclination) => inclination,
        Err(error) => {
            out.status = StairStatus::SensorFault as u32;
            out.imu_fault = imu_fault(error) as u32;
            return;
        }
    };
    out.gamma_rate_radps = inclination.rate_radps;
    out.gait_phase = match inclination.phase {
        GaitPhase::Stance => GAIT_STANCE,
        GaitPhase::Swing => GAIT_SWING,
    };
    let Some(estimate) = &result.estimate else {
        out.status = StairStatus::SensorFault as u32;
        return;
    };
    out.gamma_rad = estimate.gamma_rad;
    out.radar_height_cm = estimate.radar_height_cm;
    out.initial = dimensions(estimate.initial);
    out.enhanced = dimensions(estimate.enhanced);
    out.fused = dimensions(estimate.fused);
    if let Some(pair) = &estimate.pair {
        out.corners_valid = 1;
        out.lower = corner(&pair.lower);
        out.upper = corner(&pair.upper);
    }
    if let Some(fit) = &estimate.staircase {
        out.staircase = dimensions(Some(fit.dimensions));
        out.staircase_distance_m = fit.first_riser_x_m;
        out.staircase_risers = fit.risers;
    }
    if let Some(track) = &estimate.track {
        if let Some((distance_m, sigma_m)) = track.reported_distance() {
            out.distance_to_riser_m = distance_m;
            out.distance_sigma_m = sigma_m;
        }
        out.depth_sigma_cm = track.depth_sigma_cm;
        out.height_sigma_cm = track.height_sigma_cm;
        out.track_frames = track.frames;
        out.track_status = if track.measured {
            TrackStatus::Measured
        } else {
            TrackStatus::TrackedOnly
        } as u32;
    }
    let seen = estimate.initial.is_some() || estimate.staircase.is_some();
    out.status = match (seen, inclination.phase) {
        (true, GaitPhase::Stance) => StairStatus::Stairs,
        (true, GaitPhase::Swing) => StairStatus::LowConfidence,
        (false, _) if estimate.fused.is_some() => StairStatus::LowConfidence,
        (false, _) => StairStatus::NoStairs,
    } as u32;
}

/// Writes the frame's target list.
pub(crate) fn fill_targets(
    out: &mut StairTargets,
    facts: &FrameFacts,
    result: Option<&FrameResult>,
) {
    inherit(&mut out.header, facts);
    let targets = result.map_or(&[][..], |result| result.targets);
    let kept = targets.len().min(MAX_EVENT_TARGETS);
    out.target_count = kept as u32;
    out.targets_dropped = (result.map_or(0, |r| r.targets_dropped) + targets.len() - kept) as u32;
    for (slot, target) in out.targets[..kept].iter_mut().zip(targets) {
        *slot = TargetMsg {
            range_m: target.range_m,
            angle_rad: target.angle_rad,
            power_db: target.power_db,
            snr_db: target.snr_db,
        };
    }
}
