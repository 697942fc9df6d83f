//! Datasets: which staircases and walkers make the train, validation and
//! test splits, and writing a split as a directory of recordings.
//!
//! - Lab stairs (training only): the paper's wooden lab grid, depth
//!   26–38 cm × height 10–18 cm in 2 cm steps (35 combinations).
//! - Environments: residential staircases, rise 12–22 cm and going
//!   22–37 cm with 55 cm ≤ 2R + G ≤ 70 cm, in all four materials, some with an
//!   irregular first step: 120 for training, 40 for validation, 40 for
//!   testing. The rise is stratified: environment i of a split draws its
//!   rise uniformly from the 2 cm bin i mod 5 of 12–22 cm, so every rise bin
//!   holds a fifth of each split; the going is uniform over what 2R + G
//!   allows for that rise. Dimensions are whole millimetres, and a draw equal
//!   to an earlier staircase (lab or environment, any split) is redrawn, so
//!   the splits share no staircase.
//! - Walkers (mount height 40–50 cm, speed 0.8–1.4 m/s, cadence 100–120
//!   steps/min, gait amplitude 0.8–1.2, mount tilt −20 ± 2°): 16 for
//!   training, 8 for validation, 8 for testing, drawn in turn from one
//!   stream and redrawn on a duplicate, so the splits share no walker.
//!
//! Everything is drawn from the dataset seed: the plan of every split is
//! built whichever split is written, so a split never depends on which one
//! was asked for.
//!
//! ```
//! use dimrad_sim::dataset::{DatasetPlan, Split};
//!
//! let plan = DatasetPlan::new(1);
//! assert_eq!(plan.staircases(Split::Train).len(), 155);
//! assert_eq!(plan.staircases(Split::Test).len(), 40);
//! assert_eq!(plan.recordings(Split::Test, 2).len(), 80);
//! ```

use std::fs;
use std::io::{self, Write};
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::params::{Material, PersonParams, ScatteringOverrideError, ScatteringParams, SimParams};
use crate::recording::{write_recording, RecordingError};

/// Which half of a dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// For fitting the NN.
    Train,
    /// For evaluation: no staircase and no walker of the training split.
    Test,
    /// For model selection: environments and walkers of neither other split.
    Validation,
}

impl Split {
    /// The lowercase name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
            Split::Validation => "validation",
        }
    }
}

/// A split name other than `train`, `test` or `validation`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown split {0:?}; expected train, test or validation")]
pub struct UnknownSplit(pub String);

impl std::str::FromStr for Split {
    type Err = UnknownSplit;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "train" => Ok(Split::Train),
            "test" => Ok(Split::Test),
            "validation" => Ok(Split::Validation),
            _ => Err(UnknownSplit(name.to_owned())),
        }
    }
}

/// One staircase of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StaircaseSpec {
    /// Unique name, e.g. `lab-d26-h10` or `env-test-3`.
    pub id: String,
    /// Going of the uniform steps, m.
    pub depth_m: f64,
    /// Rise of the uniform steps, m.
    pub height_m: f64,
    /// First step's depth minus the others', m.
    pub first_step_depth_delta_m: f64,
    /// First step's height minus the others', m.
    pub first_step_height_delta_m: f64,
    /// Number of risers.
    pub steps: u32,
    /// Surface material.
    pub material: Material,
    /// Lateral distance of the side wall, m, if there is one.
    pub side_wall_offset_m: Option<f64>,
    /// Its scatterers' strengths and fluctuation ([`draw_scattering`]).
    pub scattering: ScatteringParams,
}

/// One simulated walker (a test subject).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WalkerSpec {
    /// Unique name, e.g. `walker-train-3`.
    pub id: String,
    /// Mount height h_i, m.
    pub mount_height_m: f64,
    /// Mount tilt τ, degrees.
    pub mount_tilt_deg: f64,
    /// Walking speed, m/s.
    pub speed_mps: f64,
    /// Cadence, steps per minute.
    pub cadence_steps_per_min: f64,
    /// Gait amplitude scale of the tibia curve.
    pub amplitude_scale: f64,
}

impl WalkerSpec {
    /// Whether the two walkers are the same but for their names.
    pub fn same_body(&self, other: &WalkerSpec) -> bool {
        (self.mount_height_m, self.mount_tilt_deg, self.speed_mps)
            == (other.mount_height_m, other.mount_tilt_deg, other.speed_mps)
            && (self.cadence_steps_per_min, self.amplitude_scale)
                == (other.cadence_steps_per_min, other.amplitude_scale)
    }
}

/// One recording of a split: which staircase, which walker, and the
/// complete parameters and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSpec {
    /// Directory name inside the dataset.
    pub name: String,
    /// Index into [`DatasetPlan::staircases`].
    pub staircase: usize,
    /// Index into [`DatasetPlan::walkers`].
    pub walker: usize,
    /// Everything the simulation needs besides the radar configuration.
    pub params: SimParams,
    /// The recording's own seed.
    pub seed: u64,
}

/// Lab grid of the paper, cm.
const LAB_DEPTHS_CM: [u32; 7] = [26, 28, 30, 32, 34, 36, 38];
const LAB_HEIGHTS_CM: [u32; 5] = [10, 12, 14, 16, 18];
/// Environment staircases per split.
const TRAIN_ENVIRONMENTS: usize = 120;
const VALIDATION_ENVIRONMENTS: usize = 40;
const TEST_ENVIRONMENTS: usize = 40;
/// Walkers per split.
const TRAIN_WALKERS: usize = 16;
const VALIDATION_WALKERS: usize = 8;
const TEST_WALKERS: usize = 8;
/// The residential range of the environments, mm: rise, going, and the
/// bounds of 2R + G.
const RISE_MM: (u32, u32) = (120, 220);
const GOING_MM: (u32, u32) = (220, 370);
const STRIDE_RULE_MM: (u32, u32) = (550, 700);
/// Width of the rise strata, mm: environment i draws its rise from stratum
/// i mod (rise span / this).
const RISE_BIN_MM: u32 = 20;
/// Every this many recordings, another person walks through the scene.
const PERSON_EVERY: usize = 4;
/// What the plan draws, for which split, how many, in this order (the order
/// fixes every split).
const DRAW_ORDER: [(Drawn, Split, usize); 6] = [
    (Drawn::Environment, Split::Train, TRAIN_ENVIRONMENTS),
    (
        Drawn::Environment,
        Split::Validation,
        VALIDATION_ENVIRONMENTS,
    ),
    (Drawn::Environment, Split::Test, TEST_ENVIRONMENTS),
    (Drawn::Walker, Split::Train, TRAIN_WALKERS),
    (Drawn::Walker, Split::Validation, VALIDATION_WALKERS),
    (Drawn::Walker, Split::Test, TEST_WALKERS),
];
/// Random stream of the plan (the recordings' own seeds are derived apart).
const PLAN_STREAM: u64 = 100;
/// Random stream of a staircase's physics, of the seed its index derives
/// (apart from the geometry, so that the two can change independently).
const PHYSICS_STREAM: u64 = 101;

/// The staircases and walkers of every split of one dataset seed.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetPlan {
    seed: u64,
    staircases: [Vec<StaircaseSpec>; 3],
    walkers: [Vec<WalkerSpec>; 3],
}

fn split_index(split: Split) -> usize {
    match split {
        Split::Train => 0,
        Split::Test => 1,
        Split::Validation => 2,
    }
}

/// Rounds to the millimetre (or 0.001 of any unit).
fn milli(value: f64) -> f64 {
    (value * 1000.0).round() / 1000.0
}

impl DatasetPlan {
    /// Draws the plan of `seed`.
    pub fn new(seed: u64) -> DatasetPlan {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(PLAN_STREAM);
        let train_stairs: Vec<StaircaseSpec> = LAB_DEPTHS_CM
            .iter()
            .flat_map(|&d| {
                LAB_HEIGHTS_CM.iter().map(move |&h| StaircaseSpec {
                    id: format!("lab-d{d}-h{h}"),
                    depth_m: f64::from(d) / 100.0,
                    height_m: f64::from(h) / 100.0,
                    first_step_depth_delta_m: 0.0,
                    first_step_height_delta_m: 0.0,
                    steps: 4,
                    material: Material::Wood,
                    side_wall_offset_m: None,
                    scattering: ScatteringParams::default(),
                })
            })
            .collect();
        let mut staircases = [train_stairs, Vec::new(), Vec::new()];
        let mut walkers: [Vec<WalkerSpec>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for &(drawn, split, count) in &DRAW_ORDER {
            for index in 0..count {
                match drawn {
                    Drawn::Environment => {
                        let stair = draw_unique(&mut rng, &staircases, |rng| {
                            draw_environment(rng, split, index)
                        });
                        staircases[split_index(split)].push(stair);
                    }
                    Drawn::Walker => {
                        let walker =
                            draw_unique(&mut rng, &walkers, |rng| draw_walker(rng, split, index));
                        walkers[split_index(split)].push(walker);
                    }
                }
            }
        }
        for split in [Split::Train, Split::Validation, Split::Test] {
            for (index, stair) in staircases[split_index(split)].iter_mut().enumerate() {
                let mut rng = ChaCha8Rng::seed_from_u64(recording_seed(seed, split, index as u64));
                rng.set_stream(PHYSICS_STREAM);
                stair.scattering = draw_scattering(&mut rng);
            }
        }
        DatasetPlan {
            seed,
            staircases,
            walkers,
        }
    }

    /// The staircases of `split`.
    pub fn staircases(&self, split: Split) -> &[StaircaseSpec] {
        &self.staircases[split_index(split)]
    }

    /// The walkers of `split`.
    pub fn walkers(&self, split: Split) -> &[WalkerSpec] {
        &self.walkers[split_index(split)]
    }

    /// `per_staircase` recordings of every staircase of `split`, the walkers
    /// of the split taken in turn; every fourth recording has
    /// another person walking toward the walker.
    pub fn recordings(&self, split: Split, per_staircase: u32) -> Vec<RecordingSpec> {
        let walkers = self.walkers(split);
        let mut specs = Vec::new();
        for (stair_index, stair) in self.staircases(split).iter().enumerate() {
            for repeat in 0..per_staircase as usize {
                let index = specs.len();
                let walker_index = (stair_index * per_staircase as usize + repeat) % walkers.len();
                let walker = &walkers[walker_index];
                let seed = recording_seed(self.seed, split, index as u64);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut params = SimParams::default();
                params.stairs.depth_m = stair.depth_m;
                params.stairs.height_m = stair.height_m;
                params.stairs.first_step_depth_delta_m = stair.first_step_depth_delta_m;
                params.stairs.first_step_height_delta_m = stair.first_step_height_delta_m;
                params.stairs.steps = stair.steps;
                params.stairs.material = stair.material;
                params.stairs.side_wall_offset_m = stair.side_wall_offset_m;
                params.scattering = stair.scattering.clone();
                params.walker.mount_height_m = walker.mount_height_m;
                params.walker.mount_tilt_deg = walker.mount_tilt_deg;
                params.walker.speed_mps = walker.speed_mps;
                params.walker.cadence_steps_per_min = walker.cadence_steps_per_min;
                params.walker.amplitude_scale = walker.amplitude_scale;
                params.walker.initial_phase = milli(rng.random_range(0.0..1.0));
                params.walker.start_distance_m = milli(rng.random_range(3.8..4.2));
                params.radar.snr_db = milli(rng.random_range(27.0..33.0));
                if index % PERSON_EVERY == PERSON_EVERY - 1 {
                    params.person = Some(PersonParams::default());
                }
                specs.push(RecordingSpec {
                    name: format!("{}--{}--{repeat}", stair.id, walker.id),
                    staircase: stair_index,
                    walker: walker_index,
                    params,
                    seed,
                });
            }
        }
        specs
    }
}

/// The two kinds of things a plan draws.
#[derive(Debug, Clone, Copy)]
enum Drawn {
    Environment,
    Walker,
}

/// Something drawn for one split that must differ from everything drawn
/// before (but for its name).
trait Unique {
    fn same_as(&self, other: &Self) -> bool;
}

impl Unique for StaircaseSpec {
    /// Same uniform steps.
    fn same_as(&self, other: &Self) -> bool {
        self.depth_m == other.depth_m && self.height_m == other.height_m
    }
}

impl Unique for WalkerSpec {
    fn same_as(&self, other: &Self) -> bool {
        self.same_body(other)
    }
}

/// Draws until the candidate differs from everything in `drawn`.
fn draw_unique<T: Unique>(
    rng: &mut ChaCha8Rng,
    drawn: &[Vec<T>],
    mut draw: impl FnMut(&mut ChaCha8Rng) -> T,
) -> T {
    loop {
        let candidate = draw(rng);
        if !drawn
            .iter()
            .flatten()
            .any(|other| other.same_as(&candidate))
        {
            return candidate;
        }
    }
}

fn draw_environment(rng: &mut impl Rng, split: Split, index: usize) -> StaircaseSpec {
    let (depth_m, height_m) = draw_residential_step(rng, index);
    // Every other environment is "outdoor": a first step off by up to ±1 cm.
    let outdoor = index % 2 == 1;
    let mut deviation = || {
        if outdoor {
            milli(rng.random_range(-0.01..=0.01))
        } else {
            0.0
        }
    };
    let first_step_depth_delta_m = deviation();
    let first_step_height_delta_m = deviation();
    StaircaseSpec {
        id: format!("env-{}-{index}", split.name()),
        depth_m,
        height_m,
        first_step_depth_delta_m,
        first_step_height_delta_m,
        steps: rng.random_range(3..=8),
        material: Material::ALL[index % Material::ALL.len()],
        side_wall_offset_m: (!outdoor).then(|| milli(rng.random_range(0.4..1.0))),
        scattering: ScatteringParams::default(),
    }
}

fn draw_walker(rng: &mut impl Rng, split: Split, index: usize) -> WalkerSpec {
    WalkerSpec {
        id: format!("walker-{}-{index}", split.name()),
        mount_height_m: milli(rng.random_range(0.40..=0.50)),
        mount_tilt_deg: milli(rng.random_range(-22.0..=-18.0)),
        speed_mps: milli(rng.random_range(0.8..=1.4)),
        cadence_steps_per_min: milli(rng.random_range(100.0..=120.0)),
        amplitude_scale: milli(rng.random_range(0.8..=1.2)),
    }
}

/// Rise and going, m, of environment `index`: the rise uniform in its
/// stratum (whole millimetres), the going uniform over what the 2R + G rule
/// and the going range allow for it.
fn draw_residential_step(rng: &mut impl Rng, index: usize) -> (f64, f64) {
    let strata = ((RISE_MM.1 - RISE_MM.0) / RISE_BIN_MM) as usize;
    let low_mm = RISE_MM.0 + RISE_BIN_MM * (index % strata) as u32;
    let rise_mm = rng.random_range(low_mm..low_mm + RISE_BIN_MM);
    let going_low_mm = GOING_MM.0.max(STRIDE_RULE_MM.0.saturating_sub(2 * rise_mm));
    let going_high_mm = GOING_MM.1.min(STRIDE_RULE_MM.1 - 2 * rise_mm);
    let going_mm = rng.random_range(going_low_mm..=going_high_mm);
    (f64::from(going_mm) / 1000.0, f64::from(rise_mm) / 1000.0)
}

/// One staircase's scatterer strengths and fluctuation, drawn over the
/// ranges of real stairs (docs/simulator.md, "Physics per staircase").
pub fn draw_scattering(rng: &mut impl Rng) -> ScatteringParams {
    let mut log_uniform = |low: f64, high: f64| {
        let exponent: f64 = rng.random_range(low.ln()..high.ln());
        exponent.exp()
    };
    let nosing_rcs_m2 = log_uniform(0.01, 0.2);
    let corner_rcs_m2 = log_uniform(0.01, 0.3);
    let riser_rcs_per_m = log_uniform(0.005, 0.08);
    let tread_rcs_per_m = log_uniform(0.002, 0.04);
    let floor_rcs_per_m = log_uniform(0.002, 0.05);
    let floor_object_rcs_m2 = log_uniform(0.005, 0.05);
    let wall_rcs_m2 = log_uniform(0.001, 0.01);
    let mut k_factor = || {
        if rng.random_bool(RAYLEIGH_SHARE) {
            0.0
        } else {
            10f64.powf(rng.random_range(-1.0..2.0))
        }
    };
    let nosing_k_factor = k_factor();
    let corner_k_factor = k_factor();
    ScatteringParams {
        nosing_rcs_m2,
        corner_rcs_m2,
        corner_rcs_spread_db: rng.random_range(0.0..3.0),
        riser_rcs_per_m,
        tread_rcs_per_m,
        floor_rcs_per_m,
        floor_objects: rng.random_range(0..=3),
        floor_object_rcs_m2,
        wall_rcs_m2,
        nosing_k_factor,
        corner_k_factor,
        distributed_k_factor: rng.random_range(0.0..1.0),
        fluctuation_decorrelation_m: rng.random_range(0.0..0.3),
        floor_reflection: rng.random_range(0.3..0.85),
        ..ScatteringParams::default()
    }
}

/// Share of staircases whose nosings (or, drawn apart, concave corners)
/// fluctuate fully Rayleigh (K = 0).
const RAYLEIGH_SHARE: f64 = 1.0 / 6.0;

/// A recording's seed: the dataset seed, the split and the index mixed by
/// SplitMix64 steps, so neighbouring seeds do not give related streams.
fn recording_seed(seed: u64, split: Split, index: u64) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    mix(mix(mix(seed) ^ split_index(split) as u64) ^ index)
}

/// Why a dataset could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// One recording failed.
    #[error("recording {name}: {source}")]
    Recording {
        /// The recording's directory name.
        name: String,
        /// What went wrong.
        source: Box<RecordingError>,
    },
    /// The manifest could not be written.
    #[error("writing the dataset manifest failed: {0}")]
    Io(#[from] io::Error),
    /// A manifest line could not be serialised.
    #[error("serialising the dataset manifest failed: {0}")]
    Json(#[from] serde_json::Error),
    /// The scattering settings to override are not valid.
    #[error("the scattering settings: {0}")]
    Scattering(#[from] ScatteringOverrideError),
}

/// What [`write_dataset`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DatasetSummary {
    /// Recordings written.
    pub recordings: usize,
    /// Radar frames over all recordings.
    pub frames: u64,
    /// Clipped I/Q values over all recordings.
    pub clipped_values: u64,
}

/// What [`write_dataset`] writes besides the recordings.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetOptions {
    /// Recordings per staircase (each with the next walker of the split).
    pub recordings_per_staircase: u32,
    /// Frames per recording; `None` for the whole approach.
    pub frames: Option<u32>,
    /// Scattering settings every staircase takes instead of its drawn
    /// value (keys of [`ScatteringParams`]; empty: the drawn physics).
    /// The split's staircases and walkers stay, so the same approaches
    /// can be compared under other physics.
    pub scattering: toml::Table,
}

impl Default for DatasetOptions {
    /// One whole approach per staircase.
    fn default() -> Self {
        Self {
            recordings_per_staircase: 1,
            frames: None,
            scattering: toml::Table::new(),
        }
    }
}

#[derive(Serialize)]
struct ManifestLine<'a> {
    recording: &'a str,
    split: Split,
    seed: u64,
    frames: u32,
    staircase: &'a StaircaseSpec,
    walker: &'a WalkerSpec,
}

/// Writes `split` of the dataset of `seed` into `out`: one recording
/// directory per [`RecordingSpec`] and `dataset.jsonl`, one line per
/// recording with its staircase, walker and seed. `progress` is called
/// before each recording with (index, total, name).
pub fn write_dataset(
    out: &Path,
    cfg_text: &str,
    split: Split,
    seed: u64,
    options: DatasetOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<DatasetSummary, DatasetError> {
    let mut plan = DatasetPlan::new(seed);
    if !options.scattering.is_empty() {
        for stair in &mut plan.staircases[split_index(split)] {
            stair.scattering = stair.scattering.with_overrides(&options.scattering)?;
        }
    }
    let specs = plan.recordings(split, options.recordings_per_staircase);
    fs::create_dir_all(out)?;
    let mut manifest = io::BufWriter::new(fs::File::create(out.join("dataset.jsonl"))?);
    let mut summary = DatasetSummary::default();
    for (index, spec) in specs.iter().enumerate() {
        progress(index, specs.len(), &spec.name);
        let mut params = spec.params.clone();
        params.walker.frames = options.frames;
        let recording = write_recording(&out.join(&spec.name), cfg_text, &params, spec.seed)
            .map_err(|source| DatasetError::Recording {
                name: spec.name.clone(),
                source: Box::new(source),
            })?;
        serde_json::to_writer(
            &mut manifest,
            &ManifestLine {
                recording: &spec.name,
                split,
                seed: spec.seed,
                frames: recording.frames,
                staircase: &plan.staircases(split)[spec.staircase],
                walker: &plan.walkers(split)[spec.walker],
            },
        )?;
        manifest.write_all(b"\n")?;
        summary.recordings += 1;
        summary.frames += u64::from(recording.frames);
        summary.clipped_values += recording.clipped_values;
    }
    progress(specs.len(), specs.len(), "");
    manifest.flush()?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lab_grid_has_the_paper_s_35_combinations() {
        let plan = DatasetPlan::new(0);
        let lab = plan
            .staircases(Split::Train)
            .iter()
            .filter(|s| s.id.starts_with("lab-"))
            .count();
        assert_eq!(lab, 35);
    }

    const SPLITS: [Split; 3] = [Split::Train, Split::Test, Split::Validation];

    #[test]
    fn environments_cover_the_residential_range_in_every_split() {
        for seed in [1, 5] {
            let plan = DatasetPlan::new(seed);
            for split in SPLITS {
                let environments: Vec<_> = plan
                    .staircases(split)
                    .iter()
                    .filter(|s| s.id.starts_with("env-"))
                    .collect();
                for stair in &environments {
                    let (r, g) = (stair.height_m, stair.depth_m);
                    assert!(
                        (0.12..0.22).contains(&r) && (0.22..=0.37).contains(&g),
                        "{stair:?}"
                    );
                    assert!(
                        (0.55 - 1e-9..=0.70 + 1e-9).contains(&(2.0 * r + g)),
                        "{stair:?}"
                    );
                    assert!(stair.first_step_height_delta_m.abs() <= 0.01);
                }
                // Every 2 cm rise bin holds a fifth of the split; every 3 cm
                // going bin of 22–37 cm holds some.
                let count = |low: f64, high: f64, of: fn(&StaircaseSpec) -> f64| {
                    environments
                        .iter()
                        .filter(|s| (low..high).contains(&of(s)))
                        .count()
                };
                for bin in 0..5 {
                    let low = 0.12 + 0.02 * f64::from(bin);
                    let rises = count(low - 1e-9, low + 0.02 - 1e-9, |s| s.height_m);
                    assert_eq!(rises, environments.len() / 5, "{split:?} rise bin {low}");
                    let low = 0.22 + 0.03 * f64::from(bin);
                    let goings = count(low - 1e-9, low + 0.03 + 1e-9, |s| s.depth_m);
                    assert!(
                        goings * 20 >= environments.len(),
                        "{split:?} going bin {low}: {goings} of {}",
                        environments.len()
                    );
                }
            }
            assert_eq!(plan.staircases(Split::Train).len(), 155);
            for split in [Split::Validation, Split::Test] {
                assert_eq!(plan.staircases(split).len(), 40);
                assert_eq!(plan.walkers(split).len(), 8);
                assert!(plan.recordings(split, 1).len() >= 40);
            }
            assert_eq!(plan.walkers(Split::Train).len(), 16);
        }
    }

    #[test]
    fn splits_share_no_staircase_and_no_walker() {
        for seed in 0..20 {
            let plan = DatasetPlan::new(seed);
            for (index, &split) in SPLITS.iter().enumerate() {
                for &other in &SPLITS[index + 1..] {
                    for stair in plan.staircases(split) {
                        assert!(!plan.staircases(other).iter().any(|o| o.same_as(stair)));
                    }
                    for walker in plan.walkers(split) {
                        assert!(!plan.walkers(other).iter().any(|o| o.same_body(walker)));
                    }
                    let ours = plan.recordings(split, 2);
                    let theirs = plan.recordings(other, 2);
                    assert!(ours
                        .iter()
                        .all(|t| theirs.iter().all(|r| r.seed != t.seed && r.name != t.name)));
                }
            }
            assert_eq!(DatasetPlan::new(seed), plan, "the plan is deterministic");
        }
    }

    #[test]
    fn split_names_round_trip() {
        assert_eq!("train".parse::<Split>(), Ok(Split::Train));
        assert_eq!(Split::Test.name().parse::<Split>(), Ok(Split::Test));
        assert_eq!("validation".parse::<Split>(), Ok(Split::Validation));
        assert!("valid".parse::<Split>().is_err());
    }

    #[test]
    fn the_test_split_of_seed_1_is_pinned() {
        // The README's figures come from the splits of seeds 1 to 3: a
        // change of the plan must be deliberate (and the figures measured
        // again).
        let plan = DatasetPlan::new(1);
        let stair = &plan.staircases(Split::Test)[0];
        assert_eq!((stair.depth_m, stair.height_m), (0.321, 0.121));
        let walker = &plan.walkers(Split::Test)[0];
        assert_eq!(
            (walker.mount_height_m, walker.mount_tilt_deg),
            (0.406, -20.374)
        );
    }

    #[test]
    fn every_staircase_draws_its_own_physics_within_the_documented_ranges() {
        let plan = DatasetPlan::new(1);
        let all: Vec<&ScatteringParams> = SPLITS
            .iter()
            .flat_map(|&split| plan.staircases(split))
            .map(|stair| &stair.scattering)
            .collect();
        for s in &all {
            s.validate().unwrap();
            assert!((0.01..0.2).contains(&s.nosing_rcs_m2), "{s:?}");
            assert!((0.01..0.3).contains(&s.corner_rcs_m2), "{s:?}");
            assert!((0.0..3.0).contains(&s.corner_rcs_spread_db), "{s:?}");
            assert!((0.005..0.08).contains(&s.riser_rcs_per_m), "{s:?}");
            assert!((0.002..0.04).contains(&s.tread_rcs_per_m), "{s:?}");
            assert!((0.002..0.05).contains(&s.floor_rcs_per_m), "{s:?}");
            assert!(s.floor_objects <= 3, "{s:?}");
            for k in [s.nosing_k_factor, s.corner_k_factor] {
                assert!(k == 0.0 || (0.1..100.0).contains(&k), "{s:?}");
            }
            assert!((0.0..0.3).contains(&s.fluctuation_decorrelation_m), "{s:?}");
            // The floor ghost 2.8 to 21 dB below its corner.
            let ghost_db = -40.0 * s.floor_reflection.log10();
            assert!((2.8..21.0).contains(&ghost_db), "{s:?}");
        }
        // From nearly steady to fully Rayleigh, in each split.
        let share = |test: fn(&ScatteringParams) -> bool| {
            all.iter().filter(|s| test(s)).count() as f64 / all.len() as f64
        };
        assert!((0.1..0.25).contains(&share(|s| s.nosing_k_factor == 0.0)));
        assert!((0.1..0.4).contains(&share(|s| s.corner_k_factor > 10.0)));
        assert!((0.15..0.35).contains(&share(|s| s.floor_objects == 0)));
        assert!((0.4..0.6).contains(&share(|s| s.nosing_rcs_m2 > s.corner_rcs_m2)));
        // Drawn apart from the geometry: the recordings carry them.
        let recording = &plan.recordings(Split::Test, 1)[3];
        assert_eq!(
            recording.params.scattering,
            plan.staircases(Split::Test)[3].scattering
        );
    }
}
