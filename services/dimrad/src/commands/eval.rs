//! `dimrad eval --dataset DIR [--model M] [--json] [--plot FILE.png]`: the
//! paper's Table II for a dataset — MAE, RMSE and ±σ of depth and height for
//! the initial, enhanced, staircase and fused estimates, with standard
//! errors — the bias per true-rise and true-going bin, the distance to the
//! first riser, the σ calibration and coverage (conventions §4.5).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context};
use dimrad_pipeline::evaluation::{
    bin_stats, by_first_riser, by_risers_seen, evaluate_recording, BinStats, DimensionErrors,
    DistanceStats, ErrorStats, EstimateStats, FitGroupStats, RecordingEvaluation, TrackCalibration,
    GOING_BINS_CM, RISE_BINS_CM,
};
use dimrad_recording::{find_recordings, Recording};
use serde::Serialize;

use super::common::{load_model, load_settings, report_progress};
use super::plot::{plot_error_histograms, plot_rise_bias_and_distance};

/// Arguments of `dimrad eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The dataset: a directory of recordings with [truth] in their meta.toml.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Enhancement network model file; without it there are no enhanced estimates.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// One JSON object (conventions §4.5) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also draw the error histograms of initial vs enhanced estimates, the
    /// bias against the true rise and the distance error against range (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Settings file (dimrad.toml, read whole and checked); default:
    /// config/dimrad.toml if it exists, else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// The distance to the first riser as each estimate gives it.
#[derive(Debug, Serialize)]
pub struct DistanceEvaluation {
    /// The tracked distance (the event's `distance_to_riser_m`).
    pub fused: DistanceStats,
    /// The staircase fit's first riser.
    pub staircase: DistanceStats,
    /// The corner pair's lower corner.
    pub initial: DistanceStats,
}

/// The evaluation of a dataset (conventions §4.5).
#[derive(Debug, Serialize)]
pub struct DatasetEvaluation {
    /// Recordings scored.
    pub recordings: usize,
    /// Radar frames replayed.
    pub frames: u64,
    /// Share of frames with an enhanced estimate (with a model), else with an
    /// initial one.
    pub coverage: f64,
    /// Share of frames with a staircase fit.
    pub staircase_coverage: f64,
    /// Share of frames with a tracked (fused) estimate.
    pub fused_coverage: f64,
    /// Per-frame errors of the initial estimate.
    pub initial: EstimateStats,
    /// Per-frame errors of the enhanced estimate.
    pub enhanced: EstimateStats,
    /// Per-frame errors of the staircase fit.
    pub staircase: EstimateStats,
    /// Errors of each recording's last fused estimate.
    pub fused: EstimateStats,
    /// Bias and MAE per true-rise bin.
    pub by_rise: Vec<BinStats>,
    /// Bias and MAE per true-going bin.
    pub by_going: Vec<BinStats>,
    /// The staircase fit's errors by which riser it took for the first.
    pub by_first_riser: Vec<FitGroupStats>,
    /// The staircase fit's errors by how many risers it saw.
    pub by_risers: Vec<FitGroupStats>,
    /// The distance to the first riser.
    pub distance: DistanceEvaluation,
    /// The tracked estimate's σ against its errors.
    pub calibration: TrackCalibration,
}

impl DatasetEvaluation {
    /// Scores the recordings' evaluations.
    pub fn of(evaluations: &[RecordingEvaluation], with_network: bool) -> Self {
        let frames: u64 = evaluations.iter().map(|e| e.summary.frames).sum();
        let share = |count: usize| {
            if frames > 0 {
                count as f64 / frames as f64
            } else {
                0.0
            }
        };
        let covered: usize = evaluations
            .iter()
            .map(|e| {
                if with_network {
                    e.enhanced.len()
                } else {
                    e.initial.len()
                }
            })
            .sum();
        let all_frames = || evaluations.iter().flat_map(|e| &e.frames);
        let fused: Vec<DimensionErrors> = evaluations.iter().filter_map(|e| e.fused).collect();
        Self {
            recordings: evaluations.len(),
            frames,
            coverage: share(covered),
            staircase_coverage: share(all_frames().filter(|f| f.has_staircase).count()),
            fused_coverage: share(all_frames().filter(|f| f.fused.is_some()).count()),
            initial: EstimateStats::of_groups(evaluations.iter().map(|e| e.initial.as_slice())),
            enhanced: EstimateStats::of_groups(evaluations.iter().map(|e| e.enhanced.as_slice())),
            staircase: EstimateStats::of_groups(evaluations.iter().map(|e| e.staircase.as_slice())),
            fused: EstimateStats::of(&fused),
            by_rise: bin_stats(evaluations, &RISE_BINS_CM, |t| t.height_cm),
            by_going: bin_stats(evaluations, &GOING_BINS_CM, |t| t.depth_cm),
            by_first_riser: by_first_riser(evaluations),
            by_risers: by_risers_seen(evaluations),
            distance: DistanceEvaluation {
                fused: DistanceStats::of(evaluations, |f| f.distance.map(|(e, _)| e)),
                staircase: DistanceStats::of(evaluations, |f| f.staircase_distance_m),
                initial: DistanceStats::of(evaluations, |f| f.pair_distance_m),
            },
            calibration: TrackCalibration::of(evaluations),
        }
    }
}

/// Runs `dimrad eval`.
pub fn run(args: &EvalArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let settings = load_settings(args.config.as_deref())?;
    let network = args.model.as_deref().map(load_model).transpose()?;
    let recordings = find_recordings(&args.dataset)?;
    let mut evaluations = Vec::new();
    for (index, dir) in recordings.iter().enumerate() {
        report_progress(err, "evaluating recordings", index + 1, recordings.len())?;
        let recording = Recording::open(dir)?;
        let Some(evaluation) = evaluate_recording(&recording, &settings, network.clone())
            .with_context(|| format!("replaying {}", dir.display()))?
        else {
            continue;
        };
        if let Some(problem) = &evaluation.summary.imu_problem {
            writeln!(err, "warning: {problem}")?;
        }
        evaluations.push(evaluation);
    }
    if evaluations.is_empty() {
        bail!(
            "{}: no recording with [truth] in its meta.toml to score",
            args.dataset.display()
        );
    }
    let result = DatasetEvaluation::of(&evaluations, network.is_some());
    if let Some(path) = &args.plot {
        let initial: Vec<DimensionErrors> =
            evaluations.iter().flat_map(|e| e.initial.clone()).collect();
        let enhanced: Vec<DimensionErrors> = evaluations
            .iter()
            .flat_map(|e| e.enhanced.clone())
            .collect();
        plot_error_histograms(path, &initial, &enhanced)
            .with_context(|| format!("cannot draw {}", path.display()))?;
        let extra = path.with_extension("rise-distance.png");
        plot_rise_bias_and_distance(&extra, &evaluations)
            .with_context(|| format!("cannot draw {}", extra.display()))?;
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&result)?)?;
    } else {
        write_table(out, &result)?;
    }
    Ok(())
}

fn cell(value: Option<f64>) -> String {
    value.map_or("—".to_string(), |v| format!("{v:.2}"))
}

fn with_se(value: Option<f64>, se: Option<f64>) -> String {
    match (value, se) {
        (Some(v), Some(se)) => format!("{v:.2}±{se:.2}"),
        (value, _) => cell(value),
    }
}

fn percent(value: Option<f64>) -> String {
    value.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v))
}

fn write_table(out: &mut dyn Write, result: &DatasetEvaluation) -> std::io::Result<()> {
    writeln!(
        out,
        "{} recordings, {} frames, coverage {:.1} % (staircase fit {:.1} %, tracked {:.1} %)",
        result.recordings,
        result.frames,
        100.0 * result.coverage,
        100.0 * result.staircase_coverage,
        100.0 * result.fused_coverage
    )?;
    writeln!(
        out,
        "{:<18}{:>13}{:>10}{:>10}{:>13}{:>8}",
        "", "MAE±SE / cm", "RMSE / cm", "±σ / cm", "bias±SE / cm", "n"
    )?;
    let rows: [(&str, &ErrorStats); 8] = [
        ("initial depth", &result.initial.depth),
        ("initial height", &result.initial.height),
        ("enhanced depth", &result.enhanced.depth),
        ("enhanced height", &result.enhanced.height),
        ("staircase depth", &result.staircase.depth),
        ("staircase height", &result.staircase.height),
        ("fused depth", &result.fused.depth),
        ("fused height", &result.fused.height),
    ];
    for (name, stats) in rows {
        writeln!(
            out,
            "{name:<18}{:>13}{:>10}{:>10}{:>13}{:>8}",
            with_se(stats.mae_cm, stats.mae_se_cm),
            cell(stats.rmse_cm),
            cell(stats.sd_cm),
            with_se(stats.bias_cm, stats.bias_se_cm),
            stats.n
        )?;
    }
    for (title, bins) in [
        ("true rise", &result.by_rise),
        ("true going", &result.by_going),
    ] {
        writeln!(
            out,
            "height bias / MAE by {title} (cm): {:<9}{:>6}{:>22}{:>22}{:>22}",
            "bin", "rec.", "initial", "staircase", "fused"
        )?;
        for bin in bins {
            let pair = |stats: &EstimateStats| {
                format!(
                    "{} / {}",
                    with_se(stats.height.bias_cm, stats.height.bias_se_cm),
                    cell(stats.height.mae_cm)
                )
            };
            writeln!(
                out,
                "{:>34}{:<9}{:>6}{:>22}{:>22}{:>22}",
                "",
                format!("{:.0}–{:.0}", bin.min_cm, bin.max_cm),
                bin.recordings,
                pair(&bin.initial),
                pair(&bin.staircase),
                pair(&bin.fused)
            )?;
        }
    }
    for (title, groups, signed) in [
        (
            "first riser taken (risers off)",
            &result.by_first_riser,
            true,
        ),
        ("risers seen", &result.by_risers, false),
    ] {
        writeln!(
            out,
            "staircase height by {title}: {:>8}{:>9}{:>22}",
            "group", "share", "bias / MAE (cm)"
        )?;
        for group in groups {
            let value = |v: i32| {
                if signed {
                    format!("{v:+}")
                } else {
                    v.to_string()
                }
            };
            let name = match (group.min, group.max) {
                (Some(min), Some(max)) if min == max => value(min),
                (None, Some(max)) => format!("≤ {}", value(max)),
                (Some(min), None) => format!("≥ {}", value(min)),
                _ => "all".to_string(),
            };
            let height = &group.staircase.height;
            // Under the heading's columns: past "staircase height by {title}: ".
            let indent = "staircase height by : ".len() + title.chars().count();
            writeln!(
                out,
                "{:indent$}{name:>8}{:>9}{:>22}",
                "",
                percent(Some(group.share)),
                format!(
                    "{} / {}",
                    with_se(height.bias_cm, height.bias_se_cm),
                    cell(height.mae_cm)
                ),
            )?;
        }
    }
    writeln!(
        out,
        "distance to the first riser: {:<10}{:>13}{:>10}{:>10}{:>10}{:>8}",
        "", "MAE±SE / cm", "≤ 5 cm", "≤ 10 cm", "reported", "n"
    )?;
    for (name, stats) in [
        ("fused", &result.distance.fused),
        ("staircase", &result.distance.staircase),
        ("initial (pair)", &result.distance.initial),
    ] {
        writeln!(
            out,
            "{:>29}{name:<10}{:>13}{:>10}{:>10}{:>10}{:>8}",
            "",
            with_se(stats.mae_cm, stats.mae_se_cm),
            percent(stats.within_5cm),
            percent(stats.within_10cm),
            percent(stats.reported),
            stats.n
        )?;
    }
    let calibration = &result.calibration;
    for (name, c) in [
        ("depth", &calibration.depth),
        ("height", &calibration.height),
        ("distance", &calibration.distance),
    ] {
        writeln!(
            out,
            "σ calibration, fused {name:<9} within 1σ {:>8}, within 2σ {:>8}, n {}",
            percent(c.within_1sigma),
            percent(c.within_2sigma),
            c.n
        )?;
    }
    Ok(())
}
