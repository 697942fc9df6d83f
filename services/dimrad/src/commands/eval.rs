//! `dimrad eval --dataset DIR [--model M] [--json] [--plot FILE.png]`: the
//! paper's Table II for a dataset — MAE, RMSE and ±σ of depth and height for
//! the initial, enhanced and fused estimates — and coverage
//! (conventions §4.5).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context};
use dimrad_pipeline::evaluation::{evaluate_recording, DimensionErrors, ErrorStats, EstimateStats};
use dimrad_recording::{find_recordings, Recording};
use serde::Serialize;

use super::common::{load_model, load_settings, report_progress};
use super::plot::plot_error_histograms;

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
    /// Also draw the error histograms of initial vs enhanced estimates (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Settings file (dimrad.toml, read whole and checked); default:
    /// config/dimrad.toml if it exists, else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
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
    /// Per-frame errors of the initial estimate.
    pub initial: EstimateStats,
    /// Per-frame errors of the enhanced estimate.
    pub enhanced: EstimateStats,
    /// Errors of each recording's last fused estimate.
    pub fused: EstimateStats,
}

/// Runs `dimrad eval`.
pub fn run(args: &EvalArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let settings = load_settings(args.config.as_deref())?;
    let network = args.model.as_deref().map(load_model).transpose()?;
    let recordings = find_recordings(&args.dataset)?;
    let mut initial: Vec<DimensionErrors> = Vec::new();
    let mut enhanced: Vec<DimensionErrors> = Vec::new();
    let mut fused: Vec<DimensionErrors> = Vec::new();
    let (mut scored, mut frames, mut covered) = (0usize, 0u64, 0usize);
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
        scored += 1;
        frames += evaluation.summary.frames;
        covered += if network.is_some() {
            evaluation.enhanced.len()
        } else {
            evaluation.initial.len()
        };
        initial.extend(&evaluation.initial);
        enhanced.extend(&evaluation.enhanced);
        fused.extend(evaluation.fused);
    }
    if scored == 0 {
        bail!(
            "{}: no recording with [truth] in its meta.toml to score",
            args.dataset.display()
        );
    }
    let result = DatasetEvaluation {
        recordings: scored,
        frames,
        coverage: if frames > 0 {
            covered as f64 / frames as f64
        } else {
            0.0
        },
        initial: EstimateStats::of(&initial),
        enhanced: EstimateStats::of(&enhanced),
        fused: EstimateStats::of(&fused),
    };
    if let Some(path) = &args.plot {
        plot_error_histograms(path, &initial, &enhanced)
            .with_context(|| format!("cannot draw {}", path.display()))?;
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&result)?)?;
    } else {
        write_table(out, &result)?;
    }
    Ok(())
}

fn write_table(out: &mut dyn Write, result: &DatasetEvaluation) -> std::io::Result<()> {
    writeln!(
        out,
        "{} recordings, {} frames, coverage {:.1} %",
        result.recordings,
        result.frames,
        100.0 * result.coverage
    )?;
    writeln!(
        out,
        "{:<16}{:>10}{:>12}{:>10}{:>8}",
        "", "MAE / cm", "RMSE / cm", "±σ / cm", "n"
    )?;
    let cell = |value: Option<f64>| value.map_or("—".to_string(), |v| format!("{v:.2}"));
    let rows: [(&str, &ErrorStats); 6] = [
        ("initial depth", &result.initial.depth),
        ("initial height", &result.initial.height),
        ("enhanced depth", &result.enhanced.depth),
        ("enhanced height", &result.enhanced.height),
        ("fused depth", &result.fused.depth),
        ("fused height", &result.fused.height),
    ];
    for (name, stats) in rows {
        writeln!(
            out,
            "{name:<16}{:>10}{:>12}{:>10}{:>8}",
            cell(stats.mae_cm),
            cell(stats.rmse_cm),
            cell(stats.sd_cm),
            stats.n
        )?;
    }
    Ok(())
}
