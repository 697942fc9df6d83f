//! `dimrad sim recording|dataset`: writes simulated recordings (conventions
//! §3.5, plus truth.jsonl) with the physics simulator of `dimrad-sim`.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use dimrad_settings::cli::f64_in;
use dimrad_sim::dataset::{write_dataset, DatasetOptions, Split};
use dimrad_sim::params::{Material, ScatteringParams, SimParams};
use dimrad_sim::recording::{write_recording, Provenance};
// The Table I profile, built in (include_str!) so the command runs from any directory.
use dimrad_sim::simulation::DEFAULT_CFG;

/// Arguments of `dimrad sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// What to simulate.
    #[command(subcommand)]
    pub command: SimCommand,
}

/// The subcommands of `dimrad sim`.
#[derive(Debug, clap::Subcommand)]
pub enum SimCommand {
    /// One approach toward one staircase, as a recording directory.
    Recording(SimRecordingArgs),
    /// A train, validation or test split (residential staircases, each with
    /// its own physics; training adds the paper's lab grid): a directory of
    /// recordings and dataset.jsonl.
    Dataset(SimDatasetArgs),
    /// One emulated sensor (IWR1642, DCA1000 or WT901) streaming a
    /// simulated approach on its real interface, for `dimrad run --source
    /// uart|dca1000` without hardware; prints the settings to use.
    Device(super::sim_device::SimDeviceArgs),
}

/// Most steps of a simulated staircase (30 of 30 cm reach beyond any
/// profile's range).
const MAX_STEPS: i64 = 30;
/// Most frames of one simulated recording (at 10 frames/s, almost 3 hours).
const MAX_FRAMES: i64 = 100_000;

/// Options shared by both subcommands.
#[derive(Debug, clap::Args)]
pub struct OutputArgs {
    /// Output directory; must be empty or absent unless --force.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw: the same seed gives the same bytes
    /// (default 0; with a recording's sim.toml as --params, its seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Radar configuration (.cfg) instead of the built-in Table I profile.
    #[arg(long)]
    pub cfg: Option<PathBuf>,
    /// Write into a non-empty output directory, replacing files of the same names.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `dimrad sim recording`.
#[derive(Debug, clap::Args)]
pub struct SimRecordingArgs {
    /// Output, seed and radar configuration.
    #[command(flatten)]
    pub output: OutputArgs,
    /// All simulation parameters from a TOML file (see docs/simulator.md),
    /// or a recording's sim.toml (its parameters and seed: the same
    /// recording again); the options below override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Step depth (going), cm.
    #[arg(long, value_parser = f64_in(1.0..=200.0))]
    pub depth_cm: Option<f64>,
    /// Step height (rise), cm.
    #[arg(long, value_parser = f64_in(1.0..=300.0))]
    pub height_cm: Option<f64>,
    /// Number of steps (risers); 0: a flat floor, 1: a single riser (with a
    /// large --height-cm, a wall). Below 2 the recording has no [truth].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=MAX_STEPS))]
    pub steps: Option<u32>,
    /// Stair material: concrete, wood, ceramic or carpet.
    #[arg(long)]
    pub material: Option<Material>,
    /// Per-sample SNR of a 1 m² target at 1 m, dB.
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(-50.0..=100.0))]
    pub snr_db: Option<f64>,
    /// Mount height h_i, cm.
    #[arg(long, value_parser = f64_in(1.0..=200.0))]
    pub mount_height_cm: Option<f64>,
    /// Walking speed, m/s.
    #[arg(long, value_parser = f64_in(0.1..=5.0))]
    pub speed_mps: Option<f64>,
    /// Cadence, steps per minute.
    #[arg(long, value_parser = f64_in(10.0..=240.0))]
    pub cadence: Option<f64>,
    /// Another person walks toward the walker (a moving target).
    #[arg(long)]
    pub person: bool,
    /// Record only this many frames instead of the whole approach.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES))]
    pub frames: Option<u32>,
}

/// Arguments of `dimrad sim dataset`.
#[derive(Debug, clap::Args)]
pub struct SimDatasetArgs {
    /// Output, seed and radar configuration.
    #[command(flatten)]
    pub output: OutputArgs,
    /// Which split: train (35 lab + 120 residential staircases, 16 walkers),
    /// validation or test (40 residential staircases, 8 walkers each); no
    /// staircase and no walker is in two splits.
    #[arg(long)]
    pub split: Split,
    /// Recordings per staircase, each with the next walker of the split.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub recordings: u32,
    /// Frames per recording instead of the whole approach.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES))]
    pub frames: Option<u32>,
    /// A TOML file of scattering settings (the keys of [scattering],
    /// docs/simulator.md) that every staircase takes instead of its drawn
    /// value: the split's approaches under other physics
    /// (config/sim/*.toml).
    #[arg(long)]
    pub scattering: Option<PathBuf>,
}

/// Runs `dimrad sim`.
pub fn run(args: &SimArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    match &args.command {
        SimCommand::Recording(args) => recording(args, out),
        SimCommand::Dataset(args) => dataset(args, out, err),
        SimCommand::Device(args) => super::sim_device::run(args, out),
    }
}

fn recording(args: &SimRecordingArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let cfg_text = prepare(&args.output)?;
    let (mut params, file_seed) = match &args.params {
        Some(path) => read_params(path)?,
        None => (SimParams::default(), None),
    };
    let cm = |value: Option<f64>| value.map(|cm| cm / 100.0);
    let set = |field: &mut f64, value: Option<f64>| {
        if let Some(value) = value {
            *field = value;
        }
    };
    set(&mut params.stairs.depth_m, cm(args.depth_cm));
    set(&mut params.stairs.height_m, cm(args.height_cm));
    set(&mut params.radar.snr_db, args.snr_db);
    set(&mut params.walker.mount_height_m, cm(args.mount_height_cm));
    set(&mut params.walker.speed_mps, args.speed_mps);
    set(&mut params.walker.cadence_steps_per_min, args.cadence);
    if let Some(steps) = args.steps {
        params.stairs.steps = steps;
    }
    if let Some(material) = args.material {
        params.stairs.material = material;
    }
    if args.person {
        params.person.get_or_insert_with(Default::default);
    }
    if args.frames.is_some() {
        params.walker.frames = args.frames;
    }
    let dir = &args.output.out;
    let seed = args.output.seed.or(file_seed).unwrap_or(0);
    let summary = write_recording(dir, &cfg_text, &params, seed)
        .with_context(|| format!("cannot write the recording {}", dir.display()))?;
    writeln!(
        out,
        "{}: {} frames, {} IMU samples, {} clipped ADC values",
        dir.display(),
        summary.frames,
        summary.imu_samples,
        summary.clipped_values
    )?;
    Ok(())
}

fn dataset(args: &SimDatasetArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let cfg_text = prepare(&args.output)?;
    let scattering = match &args.scattering {
        Some(path) => {
            let invalid = || format!("invalid scattering settings in {}", path.display());
            let table: toml::Table = toml::from_str(&read(path)?).with_context(invalid)?;
            ScatteringParams::default()
                .with_overrides(&table)
                .with_context(invalid)?;
            table
        }
        None => toml::Table::new(),
    };
    let options = DatasetOptions {
        recordings_per_staircase: args.recordings,
        frames: args.frames,
        scattering,
    };
    let dir = &args.output.out;
    let mut progress = |done: usize, total: usize, name: &str| {
        let _ = write!(err, "\r[{done:>4}/{total}] {name:<48}");
        if done == total {
            let _ = writeln!(err);
        }
    };
    let summary = write_dataset(
        dir,
        &cfg_text,
        args.split,
        args.output.seed.unwrap_or(0),
        options,
        &mut progress,
    )
    .with_context(|| format!("cannot write the dataset {}", dir.display()))?;
    writeln!(
        out,
        "{}: {} {} recordings, {} frames, {} clipped ADC values",
        dir.display(),
        summary.recordings,
        args.split.name(),
        summary.frames,
        summary.clipped_values
    )?;
    Ok(())
}

/// Checks the output directory and returns the radar configuration text.
fn prepare(output: &OutputArgs) -> anyhow::Result<String> {
    let occupied = match fs::read_dir(&output.out) {
        Ok(mut entries) => entries.next().is_some(),
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => false,
        Err(error) => {
            return Err(error).with_context(|| format!("cannot read {}", output.out.display()))
        }
    };
    if occupied && !output.force {
        bail!(
            "{} is not empty; pass --force to write into it",
            output.out.display()
        );
    }
    match &output.cfg {
        Some(path) => read(path),
        None => Ok(DEFAULT_CFG.to_owned()),
    }
}

/// The parameters of a `--params` file, and its seed when it is a
/// recording's sim.toml (a `seed` and a `[params]` table).
fn read_params(path: &Path) -> anyhow::Result<(SimParams, Option<u64>)> {
    let text = read(path)?;
    let invalid = || format!("invalid parameters in {}", path.display());
    let table: toml::Table = toml::from_str(&text).with_context(invalid)?;
    if table.contains_key("params") {
        let provenance: Provenance = toml::from_str(&text).with_context(invalid)?;
        Ok((provenance.params, Some(provenance.seed)))
    } else {
        Ok((toml::from_str(&text).with_context(invalid)?, None))
    }
}

fn read(path: &Path) -> anyhow::Result<String> {
    fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}
