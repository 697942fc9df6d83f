//! Training data and evaluation over datasets of recordings, through the
//! same replay as `dimrad replay` (paper Sec. IV, Table II).

use std::path::PathBuf;

use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_dimensioning::training::TrainingSample;
use dimrad_dimensioning::StairDimensions;
use dimrad_recording::Recording;
use serde::{Deserialize, Serialize};

use crate::config::PipelineConfig;
use crate::replay::{default_capture, pipeline_for, replay, ReplayError, ReplaySummary};

/// The staircase's measured dimensions from a recording's `meta.toml`.
pub fn recording_truth(recording: &Recording) -> Option<StairDimensions> {
    recording.meta.truth.map(|truth| StairDimensions {
        depth_cm: truth.depth_cm as f32,
        height_cm: truth.height_cm as f32,
    })
}

/// The corner pairs the real pipeline finds in a recording, paired with its
/// true dimensions (none without `[truth]`, and none when the truth lies
/// outside the pair search's standards: such a staircase cannot be measured,
/// so every pair found in it is a wrong pair, and learning from them would
/// teach the network to push in-box estimates out of the box).
pub fn training_samples(
    recording: &Recording,
    config: &PipelineConfig,
) -> Result<Vec<TrainingSample>, ReplayError> {
    let Some(truth) = recording_truth(recording) else {
        return Ok(Vec::new());
    };
    if !config.dimensioning.standards.accepts(&truth) {
        return Ok(Vec::new());
    }
    let mut pipeline = pipeline_for(recording, config, None)?;
    let mut samples = Vec::new();
    replay(
        recording,
        default_capture(recording),
        &mut pipeline,
        |frame| {
            let Some(estimate) = frame.result.estimate else {
                return;
            };
            if let (Some(features), Some(initial)) = (estimate.features, estimate.initial) {
                samples.push(TrainingSample {
                    features,
                    initial,
                    truth,
                });
            }
        },
    )?;
    Ok(samples)
}

/// Estimate − truth for depth and height, cm.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DimensionErrors {
    /// Depth error, cm.
    pub depth_cm: f32,
    /// Height error, cm.
    pub height_cm: f32,
}

impl DimensionErrors {
    fn of(estimate: StairDimensions, truth: StairDimensions) -> Self {
        Self {
            depth_cm: estimate.depth_cm - truth.depth_cm,
            height_cm: estimate.height_cm - truth.height_cm,
        }
    }
}

impl AsRef<DimensionErrors> for DimensionErrors {
    fn as_ref(&self) -> &DimensionErrors {
        self
    }
}

/// One frame's staircase fit against the truth: its errors and what it
/// saw, so that the errors can be split by the fit's two main sources
/// (which riser it took for the first, how many risers it saw).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FitScore {
    /// Depth and height errors.
    pub errors: DimensionErrors,
    /// Risers the fit saw.
    pub risers: u32,
    /// Risers between the true first riser and the one the fit took for
    /// it: 0 right, 1 one riser late, −1 one early (floor clutter taken for
    /// a riser); `None` when the truth has no first riser.
    pub first_riser_offset: Option<i32>,
}

impl AsRef<DimensionErrors> for FitScore {
    fn as_ref(&self) -> &DimensionErrors {
        &self.errors
    }
}

/// Why a recording could not be scored.
#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    /// The replay failed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// `truth.jsonl` could not be read.
    #[error("{}: {source}", path.display())]
    TruthIo {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A line of `truth.jsonl` is malformed.
    #[error("{}:{line}: {message}", path.display())]
    TruthLine {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
}

/// The per-frame truth file of a simulated recording.
pub const TRUTH_FILE: &str = "truth.jsonl";

#[derive(Debug, Deserialize)]
struct TruthCorner {
    kind: String,
    step: u32,
    x_m: f64,
}

#[derive(Debug, Deserialize)]
struct TruthLine {
    frame: u64,
    /// An explicit first-riser distance, where the simulator writes one.
    #[serde(default)]
    first_riser_x_m: Option<f64>,
    #[serde(default)]
    corners: Vec<TruthCorner>,
}

/// The true horizontal distance from the radar to the first riser in every
/// frame of a recording (index: frame), from its `truth.jsonl`: the line's
/// `first_riser_x_m` where present, else the x of the first riser's concave
/// corner. Empty when the recording has no `truth.jsonl`.
pub fn first_riser_truth(recording: &Recording) -> Result<Vec<Option<f32>>, EvaluationError> {
    let path = recording.dir.join(TRUTH_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(EvaluationError::TruthIo { path, source }),
    };
    let mut truth = Vec::new();
    for (index, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let parsed: TruthLine =
            serde_json::from_str(line).map_err(|error| EvaluationError::TruthLine {
                path: path.clone(),
                line: index + 1,
                message: error.to_string(),
            })?;
        let first = parsed.first_riser_x_m.or_else(|| {
            parsed
                .corners
                .iter()
                .find(|c| c.step == 1 && c.kind == "concave")
                .map(|c| c.x_m)
        });
        let frame = parsed.frame as usize;
        if truth.len() <= frame {
            truth.resize(frame + 1, None);
        }
        truth[frame] = first.map(|x| x as f32);
    }
    Ok(truth)
}

/// One frame's errors against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameScore {
    /// The true distance to the first riser, m (when the truth has it).
    pub first_riser_m: Option<f32>,
    /// The tracked (fused) estimate's errors and its σ (depth, height cm).
    pub fused: Option<(DimensionErrors, DimensionErrors)>,
    /// The tracked distance's error and σ, m.
    pub distance: Option<(f32, f32)>,
    /// The staircase fit's distance error, m.
    pub staircase_distance_m: Option<f32>,
    /// The corner pair's lower corner's distance error, m.
    pub pair_distance_m: Option<f32>,
    /// Whether the frame had a staircase fit.
    pub has_staircase: bool,
}

/// Per-frame errors of one recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingEvaluation {
    /// What the replay went through.
    pub summary: ReplaySummary,
    /// The staircase's true dimensions.
    pub truth: StairDimensions,
    /// Errors of the initial estimate, one per frame that has one.
    pub initial: Vec<DimensionErrors>,
    /// Errors of the enhanced estimate, one per frame that has one.
    pub enhanced: Vec<DimensionErrors>,
    /// The staircase fit of every frame that has one.
    pub staircase: Vec<FitScore>,
    /// Error of the last fused estimate of the approach.
    pub fused: Option<DimensionErrors>,
    /// Every frame's scores.
    pub frames: Vec<FrameScore>,
}

/// Replays a recording with `network` and scores every frame against its
/// truth; `None` for a recording without `[truth]`.
pub fn evaluate_recording(
    recording: &Recording,
    config: &PipelineConfig,
    network: Option<EnhancementNetwork>,
) -> Result<Option<RecordingEvaluation>, EvaluationError> {
    let Some(truth) = recording_truth(recording) else {
        return Ok(None);
    };
    let first_riser = first_riser_truth(recording)?;
    let mut pipeline = pipeline_for(recording, config, network)?;
    let mut evaluation = RecordingEvaluation {
        truth,
        ..RecordingEvaluation::default()
    };
    let mut last_fused = None;
    evaluation.summary = replay(
        recording,
        default_capture(recording),
        &mut pipeline,
        |frame| {
            let first_riser_m = first_riser.get(frame.frame as usize).copied().flatten();
            let mut score = FrameScore {
                first_riser_m,
                ..FrameScore::default()
            };
            if let Some(estimate) = frame.result.estimate {
                if let Some(initial) = estimate.initial {
                    evaluation.initial.push(DimensionErrors::of(initial, truth));
                }
                if let Some(enhanced) = estimate.enhanced {
                    evaluation
                        .enhanced
                        .push(DimensionErrors::of(enhanced, truth));
                }
                if let Some(fit) = estimate.staircase {
                    let distance_error_m = first_riser_m.map(|t| fit.first_riser_x_m - t);
                    evaluation.staircase.push(FitScore {
                        errors: DimensionErrors::of(fit.dimensions, truth),
                        risers: fit.risers,
                        first_riser_offset: distance_error_m
                            .map(|e| (e / (truth.depth_cm / 100.0)).round() as i32),
                    });
                    score.has_staircase = true;
                    score.staircase_distance_m = distance_error_m;
                }
                score.pair_distance_m = estimate
                    .pair
                    .zip(first_riser_m)
                    .map(|(pair, t)| pair.lower.x_m - t);
                if let Some(track) = estimate.track {
                    let sigma = DimensionErrors {
                        depth_cm: track.depth_sigma_cm,
                        height_cm: track.height_sigma_cm,
                    };
                    score.fused = Some((DimensionErrors::of(track.dimensions, truth), sigma));
                    score.distance = first_riser_m
                        .zip(track.reported_distance())
                        .map(|(t, (distance_m, sigma_m))| (distance_m - t, sigma_m));
                }
                last_fused = estimate.fused.or(last_fused);
            }
            evaluation.frames.push(score);
        },
    )?;
    evaluation.fused = last_fused.map(|fused| DimensionErrors::of(fused, truth));
    Ok(Some(evaluation))
}

/// Mean absolute error, root mean square error and standard deviation of a
/// set of errors (the paper's Table II columns), the mean (bias), and the
/// standard errors of MAE and bias with the recordings as independent
/// clusters (frames of one approach are correlated), cm.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ErrorStats {
    /// Mean of |e|.
    pub mae_cm: Option<f64>,
    /// sqrt(mean of e²).
    pub rmse_cm: Option<f64>,
    /// Standard deviation of e around its mean.
    pub sd_cm: Option<f64>,
    /// Mean of e.
    pub bias_cm: Option<f64>,
    /// Standard error of `mae_cm`.
    pub mae_se_cm: Option<f64>,
    /// Standard error of `bias_cm`.
    pub bias_se_cm: Option<f64>,
    /// Number of errors.
    pub n: usize,
}

/// Cluster-robust standard error of a ratio mean Σv / N over groups.
fn clustered_se(groups: &[Vec<f64>], mean: f64) -> Option<f64> {
    let used: Vec<&Vec<f64>> = groups.iter().filter(|g| !g.is_empty()).collect();
    let g = used.len();
    if g < 2 {
        return None;
    }
    let n: f64 = used.iter().map(|g| g.len() as f64).sum();
    let sum_sq: f64 = used
        .iter()
        .map(|values| (values.iter().sum::<f64>() - mean * values.len() as f64).powi(2))
        .sum();
    Some((sum_sq * g as f64 / (g as f64 - 1.0)).sqrt() / n)
}

impl ErrorStats {
    /// The statistics of `errors`, each its own cluster (all `None` when
    /// empty).
    pub fn of(errors: impl Iterator<Item = f32> + Clone) -> Self {
        let groups: Vec<Vec<f32>> = errors.map(|e| vec![e]).collect();
        Self::of_groups(&groups)
    }

    /// The statistics of errors grouped by recording.
    pub fn of_groups(groups: &[Vec<f32>]) -> Self {
        let all = || groups.iter().flatten().map(|&e| f64::from(e));
        let n = all().count();
        if n == 0 {
            return Self::default();
        }
        let count = n as f64;
        let mean = all().sum::<f64>() / count;
        let mae = all().map(f64::abs).sum::<f64>() / count;
        let mean_square = all().map(|e| e.powi(2)).sum::<f64>() / count;
        let variance = all().map(|e| (e - mean).powi(2)).sum::<f64>() / count;
        let as_f64 = |abs: bool| -> Vec<Vec<f64>> {
            groups
                .iter()
                .map(|g| {
                    g.iter()
                        .map(|&e| {
                            if abs {
                                f64::from(e).abs()
                            } else {
                                f64::from(e)
                            }
                        })
                        .collect()
                })
                .collect()
        };
        Self {
            mae_cm: Some(mae),
            rmse_cm: Some(mean_square.sqrt()),
            sd_cm: Some(variance.sqrt()),
            bias_cm: Some(mean),
            mae_se_cm: clustered_se(&as_f64(true), mae),
            bias_se_cm: clustered_se(&as_f64(false), mean),
            n,
        }
    }
}

/// Depth and height statistics of one kind of estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EstimateStats {
    /// Of the depth errors.
    pub depth: ErrorStats,
    /// Of the height errors.
    pub height: ErrorStats,
}

impl EstimateStats {
    /// The statistics of a set of errors (each its own cluster).
    pub fn of(errors: &[DimensionErrors]) -> Self {
        Self {
            depth: ErrorStats::of(errors.iter().map(|e| e.depth_cm)),
            height: ErrorStats::of(errors.iter().map(|e| e.height_cm)),
        }
    }

    /// The statistics of errors grouped by recording.
    pub fn of_groups<'a, T: AsRef<DimensionErrors> + 'a>(
        groups: impl Iterator<Item = &'a [T]> + Clone,
    ) -> Self {
        let pick = |coordinate: fn(&DimensionErrors) -> f32| -> Vec<Vec<f32>> {
            groups
                .clone()
                .map(|g| g.iter().map(|e| coordinate(e.as_ref())).collect())
                .collect()
        };
        Self {
            depth: ErrorStats::of_groups(&pick(|e| e.depth_cm)),
            height: ErrorStats::of_groups(&pick(|e| e.height_cm)),
        }
    }
}

/// Bias and MAE of the initial, staircase and fused estimates for the
/// recordings whose true rise (or going) lies in one bin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BinStats {
    /// Lower bound of the true value, cm (included).
    pub min_cm: f32,
    /// Upper bound, cm (excluded, except for the last bin).
    pub max_cm: f32,
    /// Recordings in the bin.
    pub recordings: usize,
    /// Per-frame initial estimates.
    pub initial: EstimateStats,
    /// Per-frame staircase fits.
    pub staircase: EstimateStats,
    /// The last fused estimate of each recording.
    pub fused: EstimateStats,
}

/// The true-rise bins of the evaluation, cm.
pub const RISE_BINS_CM: [f32; 6] = [12.0, 14.0, 16.0, 18.0, 20.0, 22.0];
/// The true-going bins of the evaluation, cm.
pub const GOING_BINS_CM: [f32; 6] = [22.0, 25.0, 28.0, 31.0, 34.0, 37.0];

/// Scores per bin of a true dimension (`edges`: bin bounds).
pub fn bin_stats(
    evaluations: &[RecordingEvaluation],
    edges: &[f32],
    truth: fn(&StairDimensions) -> f32,
) -> Vec<BinStats> {
    let last = edges.len().saturating_sub(2);
    edges
        .windows(2)
        .enumerate()
        .map(|(index, bounds)| {
            let inside = |e: &&RecordingEvaluation| {
                let value = truth(&e.truth);
                value >= bounds[0] && (value < bounds[1] || (index == last && value <= bounds[1]))
            };
            let members: Vec<&RecordingEvaluation> = evaluations.iter().filter(inside).collect();
            let fused: Vec<DimensionErrors> = members.iter().filter_map(|e| e.fused).collect();
            BinStats {
                min_cm: bounds[0],
                max_cm: bounds[1],
                recordings: members.len(),
                initial: EstimateStats::of_groups(members.iter().map(|e| e.initial.as_slice())),
                staircase: EstimateStats::of_groups(members.iter().map(|e| e.staircase.as_slice())),
                fused: EstimateStats::of(&fused),
            }
        })
        .collect()
}

/// The per-frame staircase errors of the fits in one group (a range of
/// first-riser offsets, or of risers seen), with the share of all fits
/// that fall in it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitGroupStats {
    /// Lowest value in the group (`None`: no lower bound).
    pub min: Option<i32>,
    /// Highest value in the group (`None`: no upper bound).
    pub max: Option<i32>,
    /// Share of the fits (of those with a value) in the group.
    pub share: f64,
    /// Their errors.
    pub staircase: EstimateStats,
}

/// The fits split by which riser they took for the first: ≤ −2, −1, 0, 1,
/// ≥ 2 risers from the true first riser.
pub fn by_first_riser(evaluations: &[RecordingEvaluation]) -> Vec<FitGroupStats> {
    let groups = [
        (None, Some(-2)),
        (Some(-1), Some(-1)),
        (Some(0), Some(0)),
        (Some(1), Some(1)),
        (Some(2), None),
    ];
    fit_groups(evaluations, &groups, |fit| fit.first_riser_offset)
}

/// The fits split by how many risers they saw: 2, 3, 4, 5, ≥ 6.
pub fn by_risers_seen(evaluations: &[RecordingEvaluation]) -> Vec<FitGroupStats> {
    let groups = [
        (Some(2), Some(2)),
        (Some(3), Some(3)),
        (Some(4), Some(4)),
        (Some(5), Some(5)),
        (Some(6), None),
    ];
    fit_groups(evaluations, &groups, |fit| i32::try_from(fit.risers).ok())
}

/// One group per (min, max) of `groups`, bounds included (`None`: open).
fn fit_groups(
    evaluations: &[RecordingEvaluation],
    groups: &[(Option<i32>, Option<i32>)],
    value: fn(&FitScore) -> Option<i32>,
) -> Vec<FitGroupStats> {
    let with_value = evaluations
        .iter()
        .flat_map(|e| &e.staircase)
        .filter(|fit| value(fit).is_some())
        .count();
    groups
        .iter()
        .map(|&(min, max)| {
            let inside = |fit: &&FitScore| {
                value(fit).is_some_and(|v| {
                    min.is_none_or(|min| v >= min) && max.is_none_or(|max| v <= max)
                })
            };
            let members: Vec<Vec<FitScore>> = evaluations
                .iter()
                .map(|e| e.staircase.iter().filter(inside).copied().collect())
                .collect();
            let count: usize = members.iter().map(Vec::len).sum();
            FitGroupStats {
                min,
                max,
                share: if with_value > 0 {
                    count as f64 / with_value as f64
                } else {
                    0.0
                },
                staircase: EstimateStats::of_groups(members.iter().map(Vec::as_slice)),
            }
        })
        .collect()
}

/// How well one kind of estimate gives the distance to the first riser, over
/// the frames whose truth has a first riser.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DistanceStats {
    /// Mean |error|, cm.
    pub mae_cm: Option<f64>,
    /// Standard error of `mae_cm` (recordings as clusters), cm.
    pub mae_se_cm: Option<f64>,
    /// Mean error, cm.
    pub bias_cm: Option<f64>,
    /// Share of the reported distances within 5 cm.
    pub within_5cm: Option<f64>,
    /// Share of the reported distances within 10 cm.
    pub within_10cm: Option<f64>,
    /// Share of the frames (with a true first riser) that report a distance.
    pub reported: Option<f64>,
    /// Distances reported.
    pub n: usize,
}

impl DistanceStats {
    /// The statistics of `error` (m) picked from every frame.
    pub fn of(evaluations: &[RecordingEvaluation], error: fn(&FrameScore) -> Option<f32>) -> Self {
        let frames = || {
            evaluations
                .iter()
                .flat_map(|e| &e.frames)
                .filter(|f| f.first_riser_m.is_some())
        };
        let eligible = frames().count();
        let groups: Vec<Vec<f32>> = evaluations
            .iter()
            .map(|e| {
                e.frames
                    .iter()
                    .filter_map(error)
                    .map(|m| m * 100.0)
                    .collect()
            })
            .collect();
        let stats = ErrorStats::of_groups(&groups);
        let n = stats.n;
        let share = |limit_cm: f32| {
            (n > 0).then(|| {
                groups
                    .iter()
                    .flatten()
                    .filter(|e| e.abs() <= limit_cm)
                    .count() as f64
                    / n as f64
            })
        };
        Self {
            mae_cm: stats.mae_cm,
            mae_se_cm: stats.mae_se_cm,
            bias_cm: stats.bias_cm,
            within_5cm: share(5.0),
            within_10cm: share(10.0),
            reported: (eligible > 0).then(|| n as f64 / eligible as f64),
            n,
        }
    }
}

/// The share of errors within 1σ and 2σ of their own reported σ.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Calibration {
    /// Share of |e| ≤ σ (68 % for a calibrated Gaussian σ).
    pub within_1sigma: Option<f64>,
    /// Share of |e| ≤ 2σ (95 %).
    pub within_2sigma: Option<f64>,
    /// Errors scored.
    pub n: usize,
}

impl Calibration {
    /// The calibration of (error, σ) pairs.
    pub fn of(pairs: impl Iterator<Item = (f32, f32)> + Clone) -> Self {
        let n = pairs.clone().count();
        let share = |k: f32| {
            (n > 0)
                .then(|| pairs.clone().filter(|(e, s)| e.abs() <= k * s).count() as f64 / n as f64)
        };
        Self {
            within_1sigma: share(1.0),
            within_2sigma: share(2.0),
            n,
        }
    }
}

/// The σ calibration of the tracked estimate, over every frame with a track.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackCalibration {
    /// Of the fused depth.
    pub depth: Calibration,
    /// Of the fused height.
    pub height: Calibration,
    /// Of the tracked distance to the first riser.
    pub distance: Calibration,
}

impl TrackCalibration {
    /// The calibration over every frame of `evaluations`.
    pub fn of(evaluations: &[RecordingEvaluation]) -> Self {
        let frames = || evaluations.iter().flat_map(|e| &e.frames);
        let fused = || frames().filter_map(|f| f.fused);
        Self {
            depth: Calibration::of(fused().map(|(e, s)| (e.depth_cm, s.depth_cm))),
            height: Calibration::of(fused().map(|(e, s)| (e.height_cm, s.height_cm))),
            distance: Calibration::of(frames().filter_map(|f| f.distance)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_statistics_follow_their_definitions() {
        let stats = ErrorStats::of([1.0f32, -1.0, 3.0, -3.0].into_iter());
        assert_eq!(stats.n, 4);
        assert_eq!(stats.mae_cm, Some(2.0));
        assert_eq!(stats.rmse_cm, Some(5f64.sqrt()));
        assert_eq!(stats.sd_cm, Some(5f64.sqrt()));
        let biased = ErrorStats::of([2.0f32, 2.0].into_iter());
        assert_eq!((biased.mae_cm, biased.sd_cm), (Some(2.0), Some(0.0)));
        assert_eq!((biased.bias_cm, biased.bias_se_cm), (Some(2.0), Some(0.0)));
        assert_eq!(ErrorStats::of(std::iter::empty()), ErrorStats::default());
    }
}

#[cfg(test)]
mod grouped_tests {
    use super::*;

    #[test]
    fn standard_errors_treat_each_recording_as_one_sample() {
        // Two recordings, each internally constant: the spread between
        // recordings is all the evidence there is.
        let stats = ErrorStats::of_groups(&[vec![1.0; 10], vec![3.0; 10]]);
        assert_eq!(stats.bias_cm, Some(2.0));
        // Σ(S_g − mean·n_g)² = 2·10², × g/(g−1) = 2, sqrt / 20 = 1.
        assert!((stats.bias_se_cm.unwrap() - 1.0).abs() < 1e-9);
        assert_eq!(ErrorStats::of_groups(&[vec![1.0]]).bias_se_cm, None);
    }

    #[test]
    fn calibration_counts_errors_within_their_own_sigma() {
        let pairs = [(0.5f32, 1.0f32), (-1.5, 1.0), (2.5, 1.0), (0.1, 0.2)];
        let calibration = Calibration::of(pairs.into_iter());
        assert_eq!(calibration.within_1sigma, Some(0.5));
        assert_eq!(calibration.within_2sigma, Some(0.75));
        assert_eq!(Calibration::of(std::iter::empty()).within_1sigma, None);
    }

    #[test]
    fn bins_hold_the_recordings_of_their_true_rise() {
        let recording = |height_cm: f32, error_cm: f32| RecordingEvaluation {
            truth: StairDimensions {
                depth_cm: 30.0,
                height_cm,
            },
            initial: vec![DimensionErrors {
                depth_cm: 0.0,
                height_cm: error_cm,
            }],
            fused: Some(DimensionErrors::default()),
            ..RecordingEvaluation::default()
        };
        let evaluations = [
            recording(13.0, 1.0),
            recording(22.0, -2.0),
            recording(25.0, 9.0),
        ];
        let bins = bin_stats(&evaluations, &RISE_BINS_CM, |t| t.height_cm);
        assert_eq!(bins.len(), 5);
        assert_eq!(bins[0].initial.height.bias_cm, Some(1.0));
        assert_eq!(bins[4].recordings, 1, "22 cm belongs to the last bin");
        assert_eq!(bins[4].initial.height.bias_cm, Some(-2.0));
        assert_eq!(bins.iter().map(|b| b.recordings).sum::<usize>(), 2);
    }

    #[test]
    fn fits_are_split_by_their_first_riser_and_the_risers_they_saw() {
        let fit = |offset: Option<i32>, risers: u32, height_cm: f32| FitScore {
            errors: DimensionErrors {
                depth_cm: 0.0,
                height_cm,
            },
            risers,
            first_riser_offset: offset,
        };
        let evaluations = [
            RecordingEvaluation {
                staircase: vec![
                    fit(Some(0), 4, -0.5),
                    fit(Some(1), 2, 2.0),
                    fit(None, 7, 9.0),
                ],
                ..RecordingEvaluation::default()
            },
            RecordingEvaluation {
                staircase: vec![fit(Some(-3), 3, -4.0), fit(Some(0), 6, 0.5)],
                ..RecordingEvaluation::default()
            },
        ];
        let by_first = by_first_riser(&evaluations);
        assert_eq!((by_first[0].min, by_first[0].max), (None, Some(-2)));
        assert_eq!(by_first[0].staircase.height.bias_cm, Some(-4.0));
        assert_eq!(by_first[2].share, 0.5, "two of the four fits with a truth");
        assert_eq!(by_first[2].staircase.height.mae_cm, Some(0.5));
        assert_eq!(by_first[3].staircase.height.n, 1);
        assert_eq!(by_first[4].staircase.height.n, 0);
        let by_risers = by_risers_seen(&evaluations);
        assert_eq!((by_risers[4].min, by_risers[4].max), (Some(6), None));
        assert_eq!(by_risers[4].staircase.height.n, 2, "6 and 7 risers");
        assert_eq!(by_risers[0].staircase.height.bias_cm, Some(2.0));
        assert_eq!(by_risers.iter().map(|g| g.share).sum::<f64>(), 1.0);
    }
}
