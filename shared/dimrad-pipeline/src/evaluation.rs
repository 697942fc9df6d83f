//! Training data and evaluation over datasets of recordings, through the
//! same replay as `dimrad replay` (paper Sec. IV, Table II).

use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_dimensioning::training::TrainingSample;
use dimrad_dimensioning::StairDimensions;
use dimrad_recording::Recording;
use serde::Serialize;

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

/// Per-frame errors of one recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingEvaluation {
    /// What the replay went through.
    pub summary: ReplaySummary,
    /// Errors of the initial estimate, one per frame that has one.
    pub initial: Vec<DimensionErrors>,
    /// Errors of the enhanced estimate, one per frame that has one.
    pub enhanced: Vec<DimensionErrors>,
    /// Error of the last fused estimate of the approach.
    pub fused: Option<DimensionErrors>,
}

/// Replays a recording with `network` and scores every frame against its
/// truth; `None` for a recording without `[truth]`.
pub fn evaluate_recording(
    recording: &Recording,
    config: &PipelineConfig,
    network: Option<EnhancementNetwork>,
) -> Result<Option<RecordingEvaluation>, ReplayError> {
    let Some(truth) = recording_truth(recording) else {
        return Ok(None);
    };
    let mut pipeline = pipeline_for(recording, config, network)?;
    let mut evaluation = RecordingEvaluation::default();
    let mut last_fused = None;
    evaluation.summary = replay(
        recording,
        default_capture(recording),
        &mut pipeline,
        |frame| {
            let Some(estimate) = frame.result.estimate else {
                return;
            };
            if let Some(initial) = estimate.initial {
                evaluation.initial.push(DimensionErrors::of(initial, truth));
            }
            if let Some(enhanced) = estimate.enhanced {
                evaluation
                    .enhanced
                    .push(DimensionErrors::of(enhanced, truth));
            }
            last_fused = estimate.fused.or(last_fused);
        },
    )?;
    evaluation.fused = last_fused.map(|fused| DimensionErrors::of(fused, truth));
    Ok(Some(evaluation))
}

/// Mean absolute error, root mean square error and standard deviation of a
/// set of errors (the paper's Table II columns), cm.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ErrorStats {
    /// Mean of |e|.
    pub mae_cm: Option<f64>,
    /// sqrt(mean of e²).
    pub rmse_cm: Option<f64>,
    /// Standard deviation of e around its mean.
    pub sd_cm: Option<f64>,
    /// Number of errors.
    pub n: usize,
}

impl ErrorStats {
    /// The statistics of `errors` (all `None` when empty).
    pub fn of(errors: impl Iterator<Item = f32> + Clone) -> Self {
        let n = errors.clone().count();
        if n == 0 {
            return Self::default();
        }
        let count = n as f64;
        let mean = errors.clone().map(f64::from).sum::<f64>() / count;
        let mae = errors.clone().map(|e| f64::from(e).abs()).sum::<f64>() / count;
        let mean_square = errors.clone().map(|e| f64::from(e).powi(2)).sum::<f64>() / count;
        let variance = errors.map(|e| (f64::from(e) - mean).powi(2)).sum::<f64>() / count;
        Self {
            mae_cm: Some(mae),
            rmse_cm: Some(mean_square.sqrt()),
            sd_cm: Some(variance.sqrt()),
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
    /// The statistics of a set of errors.
    pub fn of(errors: &[DimensionErrors]) -> Self {
        Self {
            depth: ErrorStats::of(errors.iter().map(|e| e.depth_cm)),
            height: ErrorStats::of(errors.iter().map(|e| e.height_cm)),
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
        assert_eq!(ErrorStats::of(std::iter::empty()), ErrorStats::default());
    }
}
