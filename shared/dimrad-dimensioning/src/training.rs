//! Training the enhancement network: mean squared error on normalised
//! corrections, Adam, shuffled mini-batches, seeded and deterministic.
//!
//! Backpropagation is written out for the three layers; a finite-difference
//! test checks it. The forward pass is [`Layers::forward`], the same function
//! inference runs.

use nalgebra::SVector;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::network::{
    EnhancementNetwork, Features, Layers, Normalisation, TrainingMetadata, HIDDEN_1, HIDDEN_2,
    INPUTS, OUTPUTS,
};
use crate::StairDimensions;

/// One training example: a corner pair that the real pipeline found in a
/// recording, and the recording's true dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingSample {
    /// The network inputs ([`crate::network::features`]).
    pub features: Features,
    /// The geometric estimate from the pair.
    pub initial: StairDimensions,
    /// The measured dimensions of the staircase.
    pub truth: StairDimensions,
}

impl TrainingSample {
    /// What the network learns: truth − initial, cm.
    pub fn correction(&self) -> [f32; OUTPUTS] {
        [
            self.truth.depth_cm - self.initial.depth_cm,
            self.truth.height_cm - self.initial.height_cm,
        ]
    }
}

/// Hyper-parameters of a training run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingOptions {
    /// Passes over the training samples.
    pub epochs: u32,
    /// Samples per Adam step.
    pub batch_size: usize,
    /// Adam's step size.
    pub learning_rate: f32,
    /// Seeds the initial weights and the shuffling.
    pub seed: u64,
}

impl Default for TrainingOptions {
    /// 50 epochs (as the paper), batches of 32, learning rate 3·10⁻³, seed 1.
    fn default() -> Self {
        Self {
            epochs: 50,
            batch_size: 32,
            learning_rate: 3e-3,
            seed: 1,
        }
    }
}

/// Progress after one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochReport {
    /// 1-based epoch number.
    pub epoch: u32,
    /// Mean squared error on the training samples (normalised outputs).
    pub train_loss: f32,
    /// The same on the validation samples.
    pub validation_loss: Option<f32>,
}

/// Why training could not start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TrainError {
    /// There is nothing to learn from.
    #[error("no training samples: no corner pair was found in the training recordings")]
    NoSamples,
    /// A batch must hold at least one sample.
    #[error("batch size must be at least 1")]
    ZeroBatchSize,
}

/// Trains a network on `train`, reporting each epoch (with the loss on
/// `validation`) to `on_epoch`. `dataset` is recorded in the model's
/// metadata.
pub fn train(
    train: &[TrainingSample],
    validation: &[TrainingSample],
    options: &TrainingOptions,
    dataset: &str,
    mut on_epoch: impl FnMut(&EpochReport),
) -> Result<EnhancementNetwork, TrainError> {
    if train.is_empty() {
        return Err(TrainError::NoSamples);
    }
    if options.batch_size == 0 {
        return Err(TrainError::ZeroBatchSize);
    }
    let normalisation = fit_normalisation(train);
    let normalised = |samples: &[TrainingSample]| -> Vec<NormalisedSample> {
        samples
            .iter()
            .map(|sample| NormalisedSample {
                input: normalisation.input(&sample.features),
                target: normalisation.output(sample.correction()),
            })
            .collect()
    };
    let mut train_set = normalised(train);
    let validation_set = normalised(validation);

    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut layers = glorot_uniform(&mut rng);
    let mut adam = Adam::new(options.learning_rate);
    // With validation samples, the weights of the epoch with the lowest
    // validation loss are kept (early stopping); without, the last epoch's.
    let mut best: Option<(EpochReport, Layers)> = None;
    for epoch in 1..=options.epochs {
        train_set.shuffle(&mut rng);
        for batch in train_set.chunks(options.batch_size) {
            let (_, gradient) = loss_and_gradient(&layers, batch);
            adam.step(&mut layers, &gradient);
        }
        let report = EpochReport {
            epoch,
            train_loss: mean_squared_error(&layers, &train_set),
            validation_loss: (!validation_set.is_empty())
                .then(|| mean_squared_error(&layers, &validation_set)),
        };
        on_epoch(&report);
        let improves = match (&best, report.validation_loss) {
            (None, _) | (Some(_), None) => true,
            (Some((kept, _)), Some(loss)) => kept.validation_loss.is_some_and(|kept| loss < kept),
        };
        if improves {
            best = Some((report, layers.clone()));
        }
    }
    let (report, mut layers) = best.unwrap_or_else(|| {
        let report = EpochReport {
            epoch: 0,
            train_loss: mean_squared_error(&layers, &train_set),
            validation_loss: None,
        };
        (report, layers)
    });
    let gate = gate_outputs(&mut layers, &normalisation, &validation_set);
    Ok(EnhancementNetwork {
        layers,
        normalisation,
        metadata: TrainingMetadata {
            dataset: dataset.to_string(),
            validation: None,
            seed: options.seed,
            epochs: options.epochs,
            batch_size: options.batch_size as u32,
            learning_rate: options.learning_rate,
            train_samples: train.len() as u64,
            validation_samples: validation.len() as u64,
            kept_epoch: report.epoch,
            corrected_outputs: gate.map_or([true; OUTPUTS], |gate| gate.kept),
            validation_gain_standard_errors: gate.map(|gate| gate.gain_standard_errors),
            final_train_loss: report.train_loss,
            final_validation_loss: report.validation_loss,
        },
    })
}

/// How many standard errors the validation improvement of an output must
/// reach for its correction to be kept (one-sided, ≈ 2 % chance that an
/// output with no real benefit passes).
pub const GATE_STANDARD_ERRORS: f64 = 2.0;

/// Keeps each output's correction only where it beats no correction on the
/// validation samples (staircases the network has not seen) by more than
/// chance: the mean over samples of (squared error without − with the
/// correction) must exceed [`GATE_STANDARD_ERRORS`] standard errors of that
/// mean. An output that does not is set to a correction of exactly 0 cm (its
/// last-layer row zeroed and its bias set to −mean/std). Samples of one
/// recording are correlated, so the test is optimistic rather than strict;
/// it still stops a correction whose gain is within the noise, which on the
/// simulator's held-out staircases made depth worse. Without validation
/// samples there is no gate (`None`): every output is kept.
fn gate_outputs(
    layers: &mut Layers,
    normalisation: &Normalisation,
    validation: &[NormalisedSample],
) -> Option<OutputGate> {
    if validation.is_empty() {
        return None;
    }
    let zero_correction = normalisation.output([0.0; OUTPUTS]);
    let mut gate = OutputGate {
        kept: [true; OUTPUTS],
        gain_standard_errors: [0.0; OUTPUTS],
    };
    for output in 0..OUTPUTS {
        let gains = validation.iter().map(|sample| {
            let predicted = layers.forward(&sample.input).output[output];
            let with_network = f64::from(predicted - sample.target[output]).powi(2);
            let without = f64::from(zero_correction[output] - sample.target[output]).powi(2);
            without - with_network
        });
        let count = validation.len() as f64;
        let mean = gains.clone().sum::<f64>() / count;
        let variance = gains.map(|gain| (gain - mean).powi(2)).sum::<f64>() / count;
        let standard_error = (variance / count).sqrt();
        let keep = mean > GATE_STANDARD_ERRORS * standard_error && mean > 0.0;
        gate.kept[output] = keep;
        gate.gain_standard_errors[output] = if standard_error > 0.0 {
            (mean / standard_error) as f32
        } else {
            0.0
        };
        if !keep {
            layers.w3.row_mut(output).fill(0.0);
            layers.b3[output] = zero_correction[output];
        }
    }
    Some(gate)
}

/// What the output gate decided.
#[derive(Debug, Clone, Copy)]
struct OutputGate {
    /// Whether each output's correction was kept.
    kept: [bool; OUTPUTS],
    /// Each output's mean gain in standard errors of the mean.
    gain_standard_errors: [f32; OUTPUTS],
}

/// A sample in the network's normalised units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalisedSample {
    /// Normalised input.
    pub input: SVector<f32, INPUTS>,
    /// Normalised target output.
    pub target: SVector<f32, OUTPUTS>,
}

fn fit_normalisation(samples: &[TrainingSample]) -> Normalisation {
    fn mean_std<const N: usize>(
        rows: impl Iterator<Item = [f32; N]> + Clone,
    ) -> ([f32; N], [f32; N]) {
        let count = rows.clone().count() as f64;
        let mut mean = [0f64; N];
        for row in rows.clone() {
            for (sum, value) in mean.iter_mut().zip(row) {
                *sum += f64::from(value) / count;
            }
        }
        let mut variance = [0f64; N];
        for row in rows {
            for ((sum, value), mean) in variance.iter_mut().zip(row).zip(mean) {
                *sum += (f64::from(value) - mean).powi(2) / count;
            }
        }
        let std = variance.map(|v| if v > 1e-12 { v.sqrt() as f32 } else { 1.0 });
        (mean.map(|m| m as f32), std)
    }
    let (input_mean, input_std) = mean_std(samples.iter().map(|s| s.features));
    let (output_mean, output_std) = mean_std(samples.iter().map(|s| s.correction()));
    Normalisation {
        input_mean,
        input_std,
        output_mean,
        output_std,
    }
}

/// Glorot-uniform weights, zero biases.
fn glorot_uniform(rng: &mut ChaCha8Rng) -> Layers {
    let mut layers = Layers::zeros();
    let mut fill = |weights: &mut [f32], fan_in: usize, fan_out: usize| {
        let limit = (6.0 / (fan_in + fan_out) as f32).sqrt();
        weights
            .iter_mut()
            .for_each(|w| *w = rng.random_range(-limit..limit));
    };
    fill(layers.w1.as_mut_slice(), INPUTS, HIDDEN_1);
    fill(layers.w2.as_mut_slice(), HIDDEN_1, HIDDEN_2);
    fill(layers.w3.as_mut_slice(), HIDDEN_2, OUTPUTS);
    layers
}

/// Mean squared error over samples and outputs.
pub fn mean_squared_error(layers: &Layers, samples: &[NormalisedSample]) -> f32 {
    let sum: f64 = samples
        .iter()
        .map(|sample| {
            let error = layers.forward(&sample.input).output - sample.target;
            f64::from(error.norm_squared())
        })
        .sum();
    (sum / (samples.len() * OUTPUTS) as f64) as f32
}

/// The batch's mean squared error and its gradient with respect to every
/// weight and bias, by backpropagation.
pub fn loss_and_gradient(layers: &Layers, batch: &[NormalisedSample]) -> (f32, Layers) {
    let mut gradient = Layers::zeros();
    let mut loss = 0f64;
    let scale = 2.0 / (batch.len() * OUTPUTS) as f32;
    for sample in batch {
        let a = layers.forward(&sample.input);
        let error = a.output - sample.target;
        loss += f64::from(error.norm_squared());
        let d_output = error * scale;
        gradient.w3 += d_output * a.hidden_2.transpose();
        gradient.b3 += d_output;
        let d_hidden_2 =
            (layers.w3.transpose() * d_output).component_mul(&a.hidden_2.map(|h| 1.0 - h * h));
        gradient.w2 += d_hidden_2 * a.hidden_1.transpose();
        gradient.b2 += d_hidden_2;
        let d_hidden_1 =
            (layers.w2.transpose() * d_hidden_2).component_mul(&a.hidden_1.map(|h| 1.0 - h * h));
        gradient.w1 += d_hidden_1 * a.input.transpose();
        gradient.b1 += d_hidden_1;
    }
    ((loss / (batch.len() * OUTPUTS) as f64) as f32, gradient)
}

/// Adam (Kingma & Ba) with the usual β₁ = 0.9, β₂ = 0.999, ε = 10⁻⁸.
struct Adam {
    learning_rate: f32,
    first_moment: Layers,
    second_moment: Layers,
    steps: i32,
}

impl Adam {
    const BETA_1: f32 = 0.9;
    const BETA_2: f32 = 0.999;
    const EPSILON: f32 = 1e-8;

    fn new(learning_rate: f32) -> Self {
        Self {
            learning_rate,
            first_moment: Layers::zeros(),
            second_moment: Layers::zeros(),
            steps: 0,
        }
    }

    fn step(&mut self, layers: &mut Layers, gradient: &Layers) {
        self.steps += 1;
        let first_correction = 1.0 - Self::BETA_1.powi(self.steps);
        let second_correction = 1.0 - Self::BETA_2.powi(self.steps);
        let parameters = layers.parameters_mut();
        let gradients = gradient.parameters();
        let firsts = self.first_moment.parameters_mut();
        let seconds = self.second_moment.parameters_mut();
        for (((params, grads), firsts), seconds) in parameters
            .into_iter()
            .zip(gradients)
            .zip(firsts)
            .zip(seconds)
        {
            for (((param, grad), first), second) in params
                .iter_mut()
                .zip(grads)
                .zip(firsts.iter_mut())
                .zip(seconds.iter_mut())
            {
                *first = Self::BETA_1 * *first + (1.0 - Self::BETA_1) * grad;
                *second = Self::BETA_2 * *second + (1.0 - Self::BETA_2) * grad * grad;
                let step = (*first / first_correction)
                    / ((*second / second_correction).sqrt() + Self::EPSILON);
                *param -= self.learning_rate * step;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Corner pairs seen through a radar with a systematic error the
    /// network can learn: ranges 2 % long, angles 0.03 rad high.
    fn samples(count: usize, seed: u64) -> Vec<TrainingSample> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let truth = StairDimensions {
                    depth_cm: rng.random_range(24.0..34.0),
                    height_cm: rng.random_range(12.0..20.0),
                };
                let x1: f32 = rng.random_range(0.8..3.0);
                let y1: f32 = -rng.random_range(0.2..0.5);
                let (x2, y2) = (x1 + truth.depth_cm / 100.0, y1 + truth.height_cm / 100.0);
                let seen = |x: f32, y: f32| (x.hypot(y) * 1.02, y.atan2(x) + 0.03);
                let ((r1, t1), (r2, t2)) = (seen(x1, y1), seen(x2, y2));
                let initial = StairDimensions {
                    depth_cm: (r2 * t2.cos() - r1 * t1.cos()) * 100.0,
                    height_cm: (r2 * t2.sin() - r1 * t1.sin()) * 100.0,
                };
                TrainingSample {
                    features: [r1, t1, r2, t2, 44.0, -0.35],
                    initial,
                    truth,
                }
            })
            .collect()
    }

    #[test]
    fn backpropagation_matches_finite_differences() {
        let train = samples(8, 3);
        let normalisation = fit_normalisation(&train);
        let batch: Vec<NormalisedSample> = train
            .iter()
            .map(|s| NormalisedSample {
                input: normalisation.input(&s.features),
                target: normalisation.output(s.correction()),
            })
            .collect();
        let layers = glorot_uniform(&mut ChaCha8Rng::seed_from_u64(9));
        let (_, gradient) = loss_and_gradient(&layers, &batch);
        let epsilon = 1e-2f32;
        let mut checked = 0;
        for (block, analytic) in gradient.parameters().iter().enumerate() {
            for (index, &analytic) in analytic.iter().enumerate() {
                let loss_with = |delta: f32| {
                    let mut moved = layers.clone();
                    moved.parameters_mut()[block][index] += delta;
                    f64::from(loss_and_gradient(&moved, &batch).0)
                };
                let numeric = ((loss_with(epsilon) - loss_with(-epsilon))
                    / (2.0 * f64::from(epsilon))) as f32;
                let tolerance = 2e-3 + 2e-2 * (numeric.abs() + analytic.abs());
                assert!(
                    (numeric - analytic).abs() <= tolerance,
                    "parameter block {block} index {index}: numeric {numeric}, backprop {analytic}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 6 * 16 + 16 + 16 * 8 + 8 + 8 * 2 + 2);
    }

    #[test]
    fn training_learns_a_systematic_error_and_is_deterministic() {
        let train_set = samples(800, 1);
        let validation = samples(200, 2);
        let options = TrainingOptions {
            epochs: 30,
            ..TrainingOptions::default()
        };
        let mut losses = Vec::new();
        let network = train(&train_set, &validation, &options, "synthetic", |report| {
            losses.push(report.validation_loss.unwrap())
        })
        .unwrap();
        assert!(losses.last().unwrap() < &(losses[0] * 0.5), "{losses:?}");
        let error = |estimate: &dyn Fn(&TrainingSample) -> StairDimensions| -> f32 {
            validation
                .iter()
                .map(|s| {
                    let e = estimate(s);
                    (s.truth.depth_cm - e.depth_cm).abs() + (s.truth.height_cm - e.height_cm).abs()
                })
                .sum()
        };
        let before = error(&|s| s.initial);
        let after = error(&|s| network.enhance(&s.features, s.initial));
        assert!(after < before * 0.3, "{after} vs {before}");

        let again = train(&train_set, &validation, &options, "synthetic", |_| {}).unwrap();
        assert_eq!(again, network, "same seed, same model, bit for bit");
    }

    #[test]
    fn an_output_that_does_not_generalise_is_gated_to_zero() {
        // Height errors are pure noise here: nothing to learn, so the
        // height output must end up correcting by exactly 0 cm.
        let noisy = |count, seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            samples(count, seed)
                .into_iter()
                .map(|mut s| {
                    s.initial.height_cm = s.truth.height_cm + rng.random_range(-3.0..3.0);
                    s
                })
                .collect::<Vec<_>>()
        };
        let validation = noisy(200, 12);
        let network = train(
            &noisy(400, 11),
            &validation,
            &TrainingOptions::default(),
            "synthetic",
            |_| {},
        )
        .unwrap();
        assert_eq!(network.metadata.corrected_outputs, [true, false]);
        let gains = network.metadata.validation_gain_standard_errors.unwrap();
        assert!(gains[0] > GATE_STANDARD_ERRORS as f32, "{gains:?}");
        assert!(gains[1] <= GATE_STANDARD_ERRORS as f32, "{gains:?}");
        for sample in &validation {
            assert!(network.correction(&sample.features).height_cm.abs() < 1e-4);
        }
    }

    #[test]
    fn training_without_samples_fails_clearly() {
        assert_eq!(
            train(&[], &[], &TrainingOptions::default(), "empty", |_| {}),
            Err(TrainError::NoSamples)
        );
    }

    #[test]
    fn the_model_file_roundtrips_bit_for_bit() {
        let network = train(
            &samples(64, 4),
            &[],
            &TrainingOptions {
                epochs: 2,
                ..TrainingOptions::default()
            },
            "synthetic",
            |_| {},
        )
        .unwrap();
        let text = network.to_json();
        let loaded = EnhancementNetwork::from_json(&text, "model.json").unwrap();
        assert_eq!(loaded, network);
        let sample = samples(1, 5)[0];
        assert_eq!(
            loaded.enhance(&sample.features, sample.initial),
            network.enhance(&sample.features, sample.initial)
        );
    }

    #[test]
    fn a_broken_model_file_is_rejected_with_its_name() {
        let network = train(
            &samples(16, 6),
            &[],
            &TrainingOptions {
                epochs: 1,
                ..TrainingOptions::default()
            },
            "synthetic",
            |_| {},
        )
        .unwrap();
        let text = network.to_json();
        let error = EnhancementNetwork::from_json("{", "m.json").unwrap_err();
        assert!(
            error.to_string().starts_with("m.json: not a model file"),
            "{error}"
        );
        let wrong_version = text.replace("\"version\": 1", "\"version\": 7");
        let error = EnhancementNetwork::from_json(&wrong_version, "m.json").unwrap_err();
        assert!(
            error.to_string().contains("version 7 is not supported"),
            "{error}"
        );
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut short = value.clone();
        short["layers"][1]["biases"] = serde_json::json!([0.0]);
        let error = EnhancementNetwork::from_json(&short.to_string(), "m.json").unwrap_err();
        assert!(
            error
                .to_string()
                .contains("layer 2: expected 8 rows of 16 weights"),
            "{error}"
        );
    }
}
