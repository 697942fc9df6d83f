//! Datasets with the paper's protocol: which staircases and walkers make
//! the train and test splits (and a validation split beyond the paper), and
//! writing a split as a directory of recordings.
//!
//! - Lab stairs: depth 26–38 cm × height 10–18 cm in 2 cm steps (35
//!   combinations), wooden, in the training split (as in the paper).
//! - Environments: staircases drawn from the building-code box (rise
//!   10–22 cm, going 22–38 cm, 55 cm ≤ 2R + G ≤ 70 cm) in all four
//!   materials, some with an irregular first step: 10 for training, 8 for
//!   testing, and 10 more for validation. Dimensions are rounded to the millimetre and a draw equal to
//!   an earlier staircase (lab or environment, either split) is redrawn, so
//!   the splits share no staircase.
//! - Walkers (mount height 40–50 cm, speed 0.8–1.4 m/s, cadence 100–120
//!   steps/min, gait amplitude 0.8–1.2, mount tilt −20 ± 2°): 8 for
//!   training, 2 for testing, 2 for validation, drawn in turn from one
//!   stream and redrawn on a duplicate, so the splits share no walker.
//! - Validation (not in the paper): environments and walkers of neither
//!   other split, for early stopping and the network's output gate. The lab
//!   grid repeats the same few depths and heights, so held-out lab
//!   staircases would reward a network that snaps to the grid; the test
//!   split's staircases, like the world's, have any dimension. The
//!   validation split is drawn after the other two, so adding it changed
//!   neither.
//!
//! Everything is drawn from the dataset seed: the plan of both splits is
//! built whichever split is written, so a split never depends on which one
//! was asked for.
//!
//! ```
//! use dimrad_sim::dataset::{DatasetPlan, Split};
//!
//! let plan = DatasetPlan::new(1);
//! assert_eq!(plan.staircases(Split::Train).len(), 45);
//! assert_eq!(plan.staircases(Split::Test).len(), 8);
//! assert_eq!(plan.recordings(Split::Test, 2).len(), 16);
//! ```

use std::fs;
use std::io::{self, Write};
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::params::{Material, PersonParams, SimParams};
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
/// Environment staircases and walkers per split (paper: 10 + 8, 8 + 2).
const TRAIN_ENVIRONMENTS: usize = 10;
const TEST_ENVIRONMENTS: usize = 8;
const TRAIN_WALKERS: usize = 8;
const TEST_WALKERS: usize = 2;
/// Environment staircases and walkers of the validation split.
const VALIDATION_ENVIRONMENTS: usize = 10;
const VALIDATION_WALKERS: usize = 2;
/// Every this many recordings, another person walks through the scene.
const PERSON_EVERY: usize = 4;
/// What the plan draws, for which split, how many, in this order: the order
/// fixes every split (the validation split comes last, so adding it changed
/// neither other split).
const DRAW_ORDER: [(Drawn, Split, usize); 6] = [
    (Drawn::Environment, Split::Train, TRAIN_ENVIRONMENTS),
    (Drawn::Environment, Split::Test, TEST_ENVIRONMENTS),
    (Drawn::Walker, Split::Train, TRAIN_WALKERS),
    (Drawn::Walker, Split::Test, TEST_WALKERS),
    (
        Drawn::Environment,
        Split::Validation,
        VALIDATION_ENVIRONMENTS,
    ),
    (Drawn::Walker, Split::Validation, VALIDATION_WALKERS),
];
/// Random stream of the plan (the recordings' own seeds are derived apart).
const PLAN_STREAM: u64 = 100;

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
    let (depth_m, height_m) = loop {
        let rise = milli(rng.random_range(0.10..=0.22));
        let going = milli(rng.random_range(0.22..=0.38));
        if (0.55..=0.70).contains(&(2.0 * rise + going)) {
            break (going, rise);
        }
    };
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DatasetOptions {
    /// Recordings per staircase (each with the next walker of the split).
    pub recordings_per_staircase: u32,
    /// Frames per recording; `None` for the whole approach.
    pub frames: Option<u32>,
}

impl Default for DatasetOptions {
    /// One whole approach per staircase.
    fn default() -> Self {
        Self {
            recordings_per_staircase: 1,
            frames: None,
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
    let plan = DatasetPlan::new(seed);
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

    #[test]
    fn environments_obey_the_building_code_box() {
        let plan = DatasetPlan::new(5);
        for stair in plan
            .staircases(Split::Train)
            .iter()
            .chain(plan.staircases(Split::Test))
        {
            if stair.id.starts_with("env-") {
                let (r, g) = (stair.height_m, stair.depth_m);
                assert!(
                    (0.10..=0.22).contains(&r) && (0.22..=0.38).contains(&g),
                    "{stair:?}"
                );
                assert!(
                    (0.55 - 1e-9..=0.70 + 1e-9).contains(&(2.0 * r + g)),
                    "{stair:?}"
                );
                assert!(stair.first_step_height_delta_m.abs() <= 0.01);
            }
        }
    }

    #[test]
    fn splits_share_no_staircase_and_no_walker() {
        const SPLITS: [Split; 3] = [Split::Train, Split::Test, Split::Validation];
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
            assert_eq!(plan.staircases(Split::Validation).len(), 10);
            assert_eq!(plan.walkers(Split::Validation).len(), 2);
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
    fn the_validation_split_left_the_published_test_split_as_it_was() {
        // The README's figures come from the test split of seed 1; drawing
        // the validation split last kept it (and the training split) intact.
        let plan = DatasetPlan::new(1);
        let stair = &plan.staircases(Split::Test)[0];
        assert_eq!((stair.depth_m, stair.height_m), (0.246, 0.207));
        let walker = &plan.walkers(Split::Test)[0];
        assert_eq!(
            (walker.mount_height_m, walker.mount_tilt_deg),
            (0.424, -18.634)
        );
    }
}
