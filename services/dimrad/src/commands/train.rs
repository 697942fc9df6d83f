//! `dimrad train --dataset DIR --out MODEL`: trains the enhancement network
//! on the corner pairs the real pipeline finds in every training recording.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use dimrad_dimensioning::network::{EnhancementNetwork, OUTPUT_NAMES};
use dimrad_dimensioning::training::{train, TrainingOptions, TrainingSample};
use dimrad_pipeline::evaluation::training_samples;
use dimrad_pipeline::PipelineConfig;
use dimrad_recording::{find_recordings, Recording};
use dimrad_settings::cli::f32_in;

use super::common::{load_settings, report_progress};

/// Arguments of `dimrad train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// The training dataset: a directory of recordings with [truth] in their meta.toml.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Where to write the model file (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Passes over the training samples.
    #[arg(long, default_value_t = TrainingOptions::default().epochs,
          value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub epochs: u32,
    /// Seed of the initial weights and the shuffling.
    #[arg(long, default_value_t = TrainingOptions::default().seed)]
    pub seed: u64,
    /// Samples per Adam step.
    #[arg(long, default_value_t = TrainingOptions::default().batch_size,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000))]
    pub batch_size: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = TrainingOptions::default().learning_rate,
          value_parser = f32_in(1e-9..=1.0))]
    pub learning_rate: f32,
    /// A separate validation dataset (e.g. real-world staircases, as the test
    /// will be): early stopping and the output gate judge the network on it,
    /// and nothing is held out of the training dataset.
    #[arg(long)]
    pub validation: Option<PathBuf>,
    /// Without --validation: every N-th staircase (distinct true depth and
    /// height, in order) is held out for validation with all its recordings;
    /// 0: none.
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=10_000))]
    pub validate_every: usize,
    /// Without --validation: every N-th walker (distinct mount height, in
    /// order) is held out for validation with all their recordings; 0: none.
    #[arg(long, default_value_t = 4, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=10_000))]
    pub validate_walkers_every: usize,
    /// Settings file (dimrad.toml, read whole and checked); default:
    /// config/dimrad.toml if it exists, else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs `dimrad train`.
pub fn run(args: &TrainArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let settings = load_settings(args.config.as_deref())?;
    let training = replay_dataset(&args.dataset, &settings, err)?;
    let (train_set, validation_set) = match &args.validation {
        Some(validation) => {
            let validation = replay_dataset(validation, &settings, err)?;
            (
                training.into_iter().flat_map(|r| r.samples).collect(),
                validation.into_iter().flat_map(|r| r.samples).collect(),
            )
        }
        None => split_for_validation(training, args.validate_every, args.validate_walkers_every),
    };
    writeln!(
        err,
        "{} training and {} validation corner pairs",
        train_set.len(),
        validation_set.len(),
    )?;
    let options = TrainingOptions {
        epochs: args.epochs,
        batch_size: args.batch_size,
        learning_rate: args.learning_rate,
        seed: args.seed,
    };
    let mut progress_error = Ok(());
    let mut network = train(
        &train_set,
        &validation_set,
        &options,
        &dataset_name(&args.dataset),
        |report| {
            let validation = report
                .validation_loss
                .map_or(String::new(), |loss| format!("  validation loss {loss:.4}"));
            if progress_error.is_ok() {
                progress_error = writeln!(
                    err,
                    "epoch {:>3}/{}  train loss {:.4}{validation}",
                    report.epoch, options.epochs, report.train_loss
                );
            }
        },
    )?;
    progress_error?;
    network.metadata.validation = Some(match &args.validation {
        Some(validation) => dataset_name(validation),
        None => format!(
            "held out of the training dataset: every {}-th staircase and every {}-th walker (0: none)",
            args.validate_every, args.validate_walkers_every
        ),
    });
    // A model that could not be loaded back (training diverged to
    // non-finite or absurd weights) is not written.
    let text = network.to_json();
    EnhancementNetwork::from_json(&text, &args.out.display().to_string())
        .context("the trained network is not a usable model; nothing was written")?;
    std::fs::write(&args.out, text + "\n")
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let metadata = &network.metadata;
    writeln!(
        out,
        "wrote {}: {} epochs, kept epoch {} (lowest validation loss): train loss {:.4}, validation loss {}",
        args.out.display(),
        metadata.epochs,
        metadata.kept_epoch,
        metadata.final_train_loss,
        metadata
            .final_validation_loss
            .map_or("n/a".to_string(), |loss| format!("{loss:.4}"))
    )?;
    if let Some(gains) = metadata.validation_gain_standard_errors {
        for ((name, gain), kept) in OUTPUT_NAMES
            .iter()
            .zip(gains)
            .zip(metadata.corrected_outputs)
        {
            writeln!(
                out,
                "{name}: validation gain {gain:.1} standard errors ({})",
                if kept { "kept" } else { "within chance: off" }
            )?;
        }
    }
    Ok(())
}

/// Replays every recording of `dataset` that has a `[truth]` into its
/// training pairs (with progress on `err`; recordings without truth are
/// skipped with a warning).
fn replay_dataset(
    dataset: &Path,
    settings: &PipelineConfig,
    err: &mut dyn Write,
) -> anyhow::Result<Vec<ReplayedRecording>> {
    let recordings = find_recordings(dataset)?;
    if recordings.is_empty() {
        bail!(
            "{}: no recordings (directories with meta.toml) found",
            dataset.display()
        );
    }
    let mut replayed = Vec::new();
    let mut without_truth = 0;
    for (index, dir) in recordings.iter().enumerate() {
        report_progress(err, "replaying recordings", index + 1, recordings.len())?;
        let recording = Recording::open(dir)?;
        let Some(truth) = recording.meta.truth else {
            without_truth += 1;
            continue;
        };
        let samples = training_samples(&recording, settings)
            .with_context(|| format!("replaying {}", dir.display()))?;
        replayed.push(ReplayedRecording {
            staircase: [truth.depth_cm, truth.height_cm],
            walker_mount_height_cm: recording.meta.mount_height_cm,
            samples,
        });
    }
    if without_truth > 0 {
        writeln!(
            err,
            "warning: {}: {without_truth} recordings without [truth] in meta.toml were skipped",
            dataset.display()
        )?;
    }
    Ok(replayed)
}

/// The training pairs of one recording and what identifies its staircase
/// and its walker.
struct ReplayedRecording {
    /// True depth and height, cm.
    staircase: [f64; 2],
    /// The walker, told apart by the mount height of their recordings, cm.
    walker_mount_height_cm: f64,
    samples: Vec<TrainingSample>,
}

/// Splits the recordings' pairs into training and validation the way the
/// test split differs from the training split: a recording validates when
/// its staircase is every `staircase_every`-th distinct staircase (by depth,
/// then height) or its walker every `walker_every`-th distinct walker (by
/// mount height); 0 turns either off. Early stopping and the output gate
/// thus judge the network on staircases and walkers it has not seen.
fn split_for_validation(
    recordings: Vec<ReplayedRecording>,
    staircase_every: usize,
    walker_every: usize,
) -> (Vec<TrainingSample>, Vec<TrainingSample>) {
    fn held_out_values(mut values: Vec<Vec<f64>>, every: usize) -> Vec<Vec<f64>> {
        values.sort_by(|a, b| {
            a.iter()
                .zip(b)
                .fold(std::cmp::Ordering::Equal, |o, (x, y)| {
                    o.then(x.total_cmp(y))
                })
        });
        values.dedup();
        values
            .into_iter()
            .enumerate()
            .filter(|(index, _)| every > 0 && index % every == every - 1)
            .map(|(_, value)| value)
            .collect()
    }
    let staircases = held_out_values(
        recordings.iter().map(|r| r.staircase.to_vec()).collect(),
        staircase_every,
    );
    let walkers = held_out_values(
        recordings
            .iter()
            .map(|r| vec![r.walker_mount_height_cm])
            .collect(),
        walker_every,
    );
    let (mut train, mut validation) = (Vec::new(), Vec::new());
    for recording in recordings {
        let held_out = staircases.contains(&recording.staircase.to_vec())
            || walkers.contains(&vec![recording.walker_mount_height_cm]);
        if held_out {
            &mut validation
        } else {
            &mut train
        }
        .extend(recording.samples);
    }
    (train, validation)
}

/// The dataset as recorded in the model's metadata: the path as given.
fn dataset_name(dataset: &Path) -> String {
    dataset.display().to_string()
}
