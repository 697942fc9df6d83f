//! `dimrad replay RECORDING [--model M] [--json]`: the whole chain on one
//! recording — raw ADC through the DSP chain, or a UART capture's point
//! cloud — frame by frame (conventions §4.1).

use std::io::Write;
use std::path::PathBuf;

use dimrad_client::TrackStatus;
use dimrad_dimensioning::tracking::TrackedStaircase;
use dimrad_dimensioning::StairDimensions;
use dimrad_pipeline::replay::{default_capture, pipeline_for, replay, RadarCapture, ReplayFrame};
use dimrad_recording::Recording;
use serde::Serialize;

use super::common::{load_model, load_settings};

/// Which capture to replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaptureArg {
    /// adc_data.bin through the host DSP chain.
    Adc,
    /// uart.dat: the chip's point clouds.
    Uart,
}

/// Arguments of `dimrad replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording directory (radar.cfg, adc_data.bin or uart.dat, imu.csv, meta.toml).
    pub recording: PathBuf,
    /// Enhancement network model file; without it there is no enhanced estimate.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// One JSON object per frame and a summary line (JSON Lines).
    #[arg(long)]
    pub json: bool,
    /// Settings file (dimrad.toml, read whole and checked); default:
    /// config/dimrad.toml if it exists, else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The capture to replay; default: adc_data.bin if present, else uart.dat.
    #[arg(long, value_enum)]
    pub capture: Option<CaptureArg>,
}

/// A dimension pair as JSON (cm).
#[derive(Serialize)]
struct DimensionsJson {
    depth_cm: f32,
    height_cm: f32,
}

impl From<StairDimensions> for DimensionsJson {
    fn from(dimensions: StairDimensions) -> Self {
        Self {
            depth_cm: dimensions.depth_cm,
            height_cm: dimensions.height_cm,
        }
    }
}

#[derive(Serialize)]
struct TargetJson {
    range_m: f32,
    angle_deg: f32,
    power_db: f32,
}

/// One line of conventions §4.1 (plus `imu_error` for frames without γ).
#[derive(Serialize)]
struct FrameJson {
    frame: u64,
    t_s: f64,
    gamma_deg: Option<f32>,
    radar_height_cm: Option<f32>,
    targets: Vec<TargetJson>,
    initial: Option<DimensionsJson>,
    enhanced: Option<DimensionsJson>,
    fused: Option<DimensionsJson>,
    staircase: Option<DimensionsJson>,
    staircase_distance_m: Option<f32>,
    staircase_risers: u32,
    distance_to_riser_m: Option<f32>,
    track_status: &'static str,
    track_frames: u32,
    depth_sigma_cm: Option<f32>,
    height_sigma_cm: Option<f32>,
    distance_sigma_m: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    imu_error: Option<String>,
}

/// The track's status as the event names it.
fn track_status(track: Option<&TrackedStaircase>) -> TrackStatus {
    match track {
        None => TrackStatus::None,
        Some(track) if track.measured => TrackStatus::Measured,
        Some(_) => TrackStatus::TrackedOnly,
    }
}

fn frame_json(frame: &ReplayFrame<'_>) -> FrameJson {
    let result = &frame.result;
    let estimate = result.estimate.as_ref();
    let fit = estimate.and_then(|e| e.staircase);
    let track = estimate.and_then(|e| e.track.as_ref());
    let distance = track.and_then(TrackedStaircase::reported_distance);
    FrameJson {
        frame: frame.frame,
        t_s: result.t_s,
        gamma_deg: estimate.map(|e| e.gamma_rad.to_degrees()),
        radar_height_cm: estimate.map(|e| e.radar_height_cm),
        targets: result
            .targets
            .iter()
            .map(|t| TargetJson {
                range_m: t.range_m,
                angle_deg: t.angle_rad.to_degrees(),
                power_db: t.power_db,
            })
            .collect(),
        initial: estimate.and_then(|e| e.initial).map(Into::into),
        enhanced: estimate.and_then(|e| e.enhanced).map(Into::into),
        fused: estimate.and_then(|e| e.fused).map(Into::into),
        staircase: fit.map(|f| f.dimensions.into()),
        staircase_distance_m: fit.map(|f| f.first_riser_x_m),
        staircase_risers: fit.map_or(0, |f| f.risers),
        distance_to_riser_m: distance.map(|(d, _)| d),
        track_status: track_status(track).name(),
        track_frames: track.map_or(0, |t| t.frames),
        depth_sigma_cm: track.map(|t| t.depth_sigma_cm),
        height_sigma_cm: track.map(|t| t.height_sigma_cm),
        distance_sigma_m: distance.map(|(_, s)| s),
        imu_error: result.inclination.err().map(|e| e.to_string()),
    }
}

fn dimensions_cell(dimensions: Option<StairDimensions>) -> String {
    dimensions.map_or_else(
        || format!("{:>13}", "—"),
        |d| format!("{:>6.1} {:>6.1}", d.depth_cm, d.height_cm),
    )
}

fn frame_line(frame: &ReplayFrame<'_>) -> String {
    let result = &frame.result;
    let (gamma, phase) = match &result.inclination {
        Ok(inclination) => (
            format!("{:>6.1}°", inclination.gamma_rad.to_degrees()),
            format!("{:?}", inclination.phase).to_lowercase(),
        ),
        Err(error) => (format!("{:>7}", "—"), format!("no IMU: {error}")),
    };
    let estimate = result.estimate.as_ref();
    let riser = estimate
        .and_then(|e| e.track)
        .and_then(|t| t.reported_distance())
        .map_or_else(
            || format!("{:>13}", "—"),
            |(distance_m, sigma_m)| format!("{distance_m:>5.2} ± {sigma_m:<5.2}"),
        );
    format!(
        "{:>5} {:>7.2} {gamma} {:>3} {}  {}  {}  {}  {riser}  {phase}",
        frame.frame,
        result.t_s,
        result.targets.len(),
        dimensions_cell(estimate.and_then(|e| e.initial)),
        dimensions_cell(estimate.and_then(|e| e.enhanced)),
        dimensions_cell(estimate.and_then(|e| e.staircase.map(|f| f.dimensions))),
        dimensions_cell(estimate.and_then(|e| e.fused)),
    )
}

/// Runs `dimrad replay`.
pub fn run(args: &ReplayArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let settings = load_settings(args.config.as_deref())?;
    let network = args.model.as_deref().map(load_model).transpose()?;
    let recording = Recording::open(&args.recording)?;
    let capture = match args.capture {
        Some(CaptureArg::Adc) => RadarCapture::RawAdc,
        Some(CaptureArg::Uart) => RadarCapture::Uart,
        None => default_capture(&recording),
    };
    let mut pipeline = pipeline_for(&recording, &settings, network)?;
    if !args.json {
        writeln!(
            out,
            "{:>5} {:>7} {:>7} {:>3} {:>13}  {:>13}  {:>13}  {:>13}  {:>13}  phase",
            "frame",
            "t_s",
            "γ",
            "tgt",
            "initial d h",
            "enhanced d h",
            "staircase d h",
            "fused d h",
            "riser m"
        )?;
    }
    let mut write_result = Ok(());
    let mut last_fused = None;
    let summary = replay(&recording, capture, &mut pipeline, |frame| {
        if let Some(fused) = frame.result.estimate.and_then(|e| e.fused) {
            last_fused = Some(fused);
        }
        if write_result.is_err() {
            return;
        }
        write_result = if args.json {
            serde_json::to_string(&frame_json(frame))
                .map_err(std::io::Error::from)
                .and_then(|line| writeln!(out, "{line}"))
        } else {
            writeln!(out, "{}", frame_line(frame))
        };
    })?;
    write_result?;
    for problem in [&summary.imu_problem, &summary.worker_state_problem]
        .into_iter()
        .flatten()
    {
        writeln!(err, "warning: {problem}")?;
    }
    if summary.trailing_partial_bytes > 0 {
        writeln!(
            err,
            "warning: trailing partial raw frame of {} bytes ignored",
            summary.trailing_partial_bytes
        )?;
    }
    let truth = recording.meta.truth;
    if args.json {
        let line = serde_json::json!({"summary": {
            "frames": summary.frames,
            "frames_with_estimate": summary.frames_with_estimate,
            "frames_without_imu": summary.frames_without_imu,
            "imu_samples": summary.imu_samples,
            "imu_problem": summary.imu_problem,
            "worker_state_restored": summary.worker_state_restored,
            "worker_state_problem": summary.worker_state_problem,
            "fused": last_fused.map(DimensionsJson::from),
            "truth": truth.map(|t| serde_json::json!({"depth_cm": t.depth_cm, "height_cm": t.height_cm})),
        }});
        writeln!(out, "{line}")?;
    } else {
        let fused = last_fused.map_or("no estimate".to_string(), |f| {
            format!("depth {:.1} cm, height {:.1} cm", f.depth_cm, f.height_cm)
        });
        let truth = truth.map_or(String::new(), |t| {
            format!(
                " (truth: depth {:.1} cm, height {:.1} cm)",
                t.depth_cm, t.height_cm
            )
        });
        writeln!(
            out,
            "{} frames, {} with an estimate, {} without IMU; fused: {fused}{truth}",
            summary.frames, summary.frames_with_estimate, summary.frames_without_imu
        )?;
    }
    Ok(())
}
