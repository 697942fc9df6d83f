//! The enhancement network (paper Sec. II-D): 6 inputs (r₁, θ₁, r₂, θ₂, h_r,
//! γ), hidden layers of 16 and 8 tanh units, 2 linear outputs.
//!
//! Choice: the outputs are the *corrections* to the geometric estimate of
//! depth and height (enhanced = initial + output), learned from the same six
//! inputs. The network thus models the hardware- and gait-induced error, as
//! the paper describes its purpose, and stays anchored to the geometry for a
//! staircase outside its training distribution.
//!
//! Inference works on fixed-size nalgebra matrices and allocates nothing;
//! training ([`crate::training`]) runs the very same [`Layers::forward`].
//! Input and output normalisation are stored with the weights in a
//! versioned, human-readable JSON model file.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::corners::CornerPair;
use crate::StairDimensions;

/// Number of inputs.
pub const INPUTS: usize = 6;
/// Units of the first hidden layer.
pub const HIDDEN_1: usize = 16;
/// Units of the second hidden layer.
pub const HIDDEN_2: usize = 8;
/// Number of outputs.
pub const OUTPUTS: usize = 2;

/// The network's inputs, in order: r₁ (m), θ₁ (rad), r₂ (m), θ₂ (rad),
/// h_r (cm), γ (rad); θ are the IMU-corrected elevations θᵗ of the lower and
/// the upper corner.
pub type Features = [f32; INPUTS];

/// Names of the inputs as the model file lists them.
pub const INPUT_NAMES: [&str; INPUTS] = [
    "r1_m",
    "theta1_rad",
    "r2_m",
    "theta2_rad",
    "radar_height_cm",
    "gamma_rad",
];
/// Names of the outputs as the model file lists them.
pub const OUTPUT_NAMES: [&str; OUTPUTS] = ["depth_correction_cm", "height_correction_cm"];

/// The inputs for one corner pair: the one place that defines them, for
/// training and for inference alike.
pub fn features(pair: &CornerPair, radar_height_cm: f32, gamma_rad: f32) -> Features {
    [
        pair.lower.range_m,
        pair.lower.elevation_rad,
        pair.upper.range_m,
        pair.upper.elevation_rad,
        radar_height_cm,
        gamma_rad,
    ]
}

/// The weights and biases of the three layers.
#[derive(Debug, Clone, PartialEq)]
pub struct Layers {
    /// 16 × 6.
    pub w1: SMatrix<f32, HIDDEN_1, INPUTS>,
    /// 16.
    pub b1: SVector<f32, HIDDEN_1>,
    /// 8 × 16.
    pub w2: SMatrix<f32, HIDDEN_2, HIDDEN_1>,
    /// 8.
    pub b2: SVector<f32, HIDDEN_2>,
    /// 2 × 8.
    pub w3: SMatrix<f32, OUTPUTS, HIDDEN_2>,
    /// 2.
    pub b3: SVector<f32, OUTPUTS>,
}

/// Every intermediate of one forward pass (what backpropagation needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Activations {
    /// Normalised input.
    pub input: SVector<f32, INPUTS>,
    /// tanh of the first layer.
    pub hidden_1: SVector<f32, HIDDEN_1>,
    /// tanh of the second layer.
    pub hidden_2: SVector<f32, HIDDEN_2>,
    /// Normalised output.
    pub output: SVector<f32, OUTPUTS>,
}

/// tanh to within 2·10⁻⁷ (absolute, and relative near 0), without the
/// library call: the 24 library calls of a forward pass took more time
/// than the rest of it. tanh|x| = 1 − 2/(e^{2|x|} + 1), which is 1 in f32 beyond |x| = 10, with
/// e^{2|x|} = 2ⁿ·e^{f·ln 2}, n the nearest integer, |f| ≤ ½, and e^z by its
/// Taylor series to z⁷ (remainder below 6·10⁻⁹ for |z| ≤ ln 2 / 2).
pub fn tanh(x: f32) -> f32 {
    const INVERSE_FACTORIALS: [f32; 8] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
    ];
    // Written out, not `min`, so that NaN stays NaN.
    let magnitude = if x.abs() > 10.0 { 10.0 } else { x.abs() };
    let power_of_two = 2.0 * std::f32::consts::LOG2_E * magnitude;
    let whole = (power_of_two + 0.5) as i32;
    let z = (power_of_two - whole as f32) * std::f32::consts::LN_2;
    let fraction = INVERSE_FACTORIALS
        .iter()
        .rev()
        .fold(0.0f32, |sum, &coefficient| sum * z + coefficient);
    // 2ⁿ for 0 ≤ n ≤ 29, from its exponent bits.
    let scale = f32::from_bits(((whole + 127) as u32) << 23);
    let exponential = fraction * scale;
    // Near 0, 1 − 2/(e^{2|x|} + 1) cancels: there the series x − x³/3 +
    // 2x⁵/15 keeps the relative error below 3·10⁻⁹.
    let square = x * x;
    let series = x * (1.0 + square * (-1.0 / 3.0 + square * (2.0 / 15.0)));
    if magnitude < 0.0625 {
        series
    } else {
        (1.0 - 2.0 / (exponential + 1.0)).copysign(x)
    }
}

impl Layers {
    /// All weights and biases zero.
    pub fn zeros() -> Self {
        Self {
            w1: SMatrix::zeros(),
            b1: SVector::zeros(),
            w2: SMatrix::zeros(),
            b2: SVector::zeros(),
            w3: SMatrix::zeros(),
            b3: SVector::zeros(),
        }
    }

    /// The forward pass on a normalised input.
    pub fn forward(&self, input: &SVector<f32, INPUTS>) -> Activations {
        let hidden_1 = (self.w1 * input + self.b1).map(tanh);
        let hidden_2 = (self.w2 * hidden_1 + self.b2).map(tanh);
        let output = self.w3 * hidden_2 + self.b3;
        Activations {
            input: *input,
            hidden_1,
            hidden_2,
            output,
        }
    }

    /// The parameters as slices, in a fixed order (w1, b1, w2, b2, w3, b3).
    pub fn parameters(&self) -> [&[f32]; 6] {
        [
            self.w1.as_slice(),
            self.b1.as_slice(),
            self.w2.as_slice(),
            self.b2.as_slice(),
            self.w3.as_slice(),
            self.b3.as_slice(),
        ]
    }

    /// The parameters as mutable slices, in the order of [`Layers::parameters`].
    pub fn parameters_mut(&mut self) -> [&mut [f32]; 6] {
        [
            self.w1.as_mut_slice(),
            self.b1.as_mut_slice(),
            self.w2.as_mut_slice(),
            self.b2.as_mut_slice(),
            self.w3.as_mut_slice(),
            self.b3.as_mut_slice(),
        ]
    }
}

/// Per-input and per-output affine normalisation: x' = (x − mean) / std.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Mean of each input over the training set.
    pub input_mean: [f32; INPUTS],
    /// Standard deviation of each input (1 where it was 0).
    pub input_std: [f32; INPUTS],
    /// Mean of each output over the training set, cm.
    pub output_mean: [f32; OUTPUTS],
    /// Standard deviation of each output, cm (1 where it was 0).
    pub output_std: [f32; OUTPUTS],
}

impl Normalisation {
    /// The normalised input vector.
    pub fn input(&self, features: &Features) -> SVector<f32, INPUTS> {
        SVector::from_fn(|i, _| (features[i] - self.input_mean[i]) / self.input_std[i])
    }

    /// A target in output units, normalised.
    pub fn output(&self, target: [f32; OUTPUTS]) -> SVector<f32, OUTPUTS> {
        SVector::from_fn(|i, _| (target[i] - self.output_mean[i]) / self.output_std[i])
    }

    /// A normalised output back in output units.
    pub fn denormalise_output(&self, output: &SVector<f32, OUTPUTS>) -> [f32; OUTPUTS] {
        [0, 1].map(|i| output[i] * self.output_std[i] + self.output_mean[i])
    }
}

/// How a model was trained, kept in its file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingMetadata {
    /// The dataset directory it was trained on.
    pub dataset: String,
    /// What it was validated on: another dataset's directory, or which
    /// recordings were held out of `dataset` (absent in older files).
    #[serde(default)]
    pub validation: Option<String>,
    /// The seed of initialisation and shuffling.
    pub seed: u64,
    /// Epochs run.
    pub epochs: u32,
    /// The epoch whose weights were kept: the one with the lowest
    /// validation loss (early stopping), or the last one without validation.
    pub kept_epoch: u32,
    /// Mini-batch size.
    pub batch_size: u32,
    /// Adam's learning rate.
    pub learning_rate: f32,
    /// Training samples (corner pairs).
    pub train_samples: u64,
    /// Validation samples.
    pub validation_samples: u64,
    /// Whether each output (depth, height) corrects the initial estimate:
    /// an output whose gain on the validation staircases was within chance
    /// is fixed at a correction of 0 cm.
    pub corrected_outputs: [bool; OUTPUTS],
    /// Each output's mean validation gain over no correction, in standard
    /// errors of that mean (what the gate compared with 2; absent in older
    /// files and without validation samples).
    #[serde(default)]
    pub validation_gain_standard_errors: Option<[f32; OUTPUTS]>,
    /// Mean squared error on normalised outputs after the kept epoch.
    pub final_train_loss: f32,
    /// The same on the validation samples (`None` without any).
    pub final_validation_loss: Option<f32>,
}

/// A trained enhancement network with its normalisation and provenance.
#[derive(Debug, Clone, PartialEq)]
pub struct EnhancementNetwork {
    /// Weights and biases.
    pub layers: Layers,
    /// Input and output normalisation.
    pub normalisation: Normalisation,
    /// How it was trained.
    pub metadata: TrainingMetadata,
}

impl EnhancementNetwork {
    /// The correction to add to the initial estimate, cm.
    pub fn correction(&self, features: &Features) -> StairDimensions {
        let activations = self.layers.forward(&self.normalisation.input(features));
        let [depth_cm, height_cm] = self.normalisation.denormalise_output(&activations.output);
        StairDimensions {
            depth_cm,
            height_cm,
        }
    }

    /// The enhanced estimate: the initial one plus the network's correction.
    pub fn enhance(&self, features: &Features, initial: StairDimensions) -> StairDimensions {
        let correction = self.correction(features);
        StairDimensions {
            depth_cm: initial.depth_cm + correction.depth_cm,
            height_cm: initial.height_cm + correction.height_cm,
        }
    }

    /// The model file's text (JSON, pretty-printed).
    pub fn to_json(&self) -> String {
        let file = ModelFile {
            format: MODEL_FORMAT.to_string(),
            version: MODEL_VERSION,
            inputs: INPUT_NAMES.map(str::to_string).to_vec(),
            outputs: OUTPUT_NAMES.map(str::to_string).to_vec(),
            activation: "tanh".to_string(),
            normalisation: self.normalisation,
            layers: vec![
                LayerFile::from_parts(&self.layers.w1, &self.layers.b1),
                LayerFile::from_parts(&self.layers.w2, &self.layers.b2),
                LayerFile::from_parts(&self.layers.w3, &self.layers.b3),
            ],
            training: self.metadata.clone(),
        };
        serde_json::to_string_pretty(&file).expect("a model always serialises")
    }

    /// Reads a model file; `source` names it in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Self, ModelLoadError> {
        let invalid = |message: String| ModelLoadError::Invalid {
            file: source.to_string(),
            message,
        };
        let file: ModelFile =
            serde_json::from_str(text).map_err(|error| ModelLoadError::Parse {
                file: source.to_string(),
                message: error.to_string(),
            })?;
        if file.format != MODEL_FORMAT {
            return Err(invalid(format!(
                "format is {:?}, expected {MODEL_FORMAT:?}",
                file.format
            )));
        }
        if file.version != MODEL_VERSION {
            return Err(invalid(format!(
                "version {} is not supported (this build reads version {MODEL_VERSION})",
                file.version
            )));
        }
        if file.inputs != INPUT_NAMES || file.outputs != OUTPUT_NAMES || file.activation != "tanh" {
            return Err(invalid(format!(
                "inputs {:?}, outputs {:?}, activation {:?}: expected {INPUT_NAMES:?}, {OUTPUT_NAMES:?}, \"tanh\"",
                file.inputs, file.outputs, file.activation
            )));
        }
        file.normalisation.check(&invalid)?;
        let [first, second, third] = <[LayerFile; 3]>::try_from(file.layers)
            .map_err(|layers| invalid(format!("{} layers, expected 3", layers.len())))?;
        let mut layers = Layers::zeros();
        first.into_parts(&mut layers.w1, &mut layers.b1, 1, &invalid)?;
        second.into_parts(&mut layers.w2, &mut layers.b2, 2, &invalid)?;
        third.into_parts(&mut layers.w3, &mut layers.b3, 3, &invalid)?;
        Ok(Self {
            layers,
            normalisation: file.normalisation,
            metadata: file.training,
        })
    }
}

/// Largest magnitude of a weight, a bias or a mean in a model file: with
/// it (and [`MIN_STD`]..=[`MAX_STD`]) every output of the network stays
/// finite for every finite input.
pub const MAX_PARAMETER: f32 = 1e6;
/// Smallest normalisation standard deviation of a model file.
pub const MIN_STD: f32 = 1e-6;
/// Largest normalisation standard deviation of a model file.
pub const MAX_STD: f32 = 1e6;

/// `value` (named `field`) must be finite as an `f32` and at most
/// [`MAX_PARAMETER`] in magnitude.
fn check_parameter(
    field: &str,
    value: f32,
    invalid: &dyn Fn(String) -> ModelLoadError,
) -> Result<(), ModelLoadError> {
    if value.abs() <= MAX_PARAMETER {
        Ok(())
    } else {
        Err(invalid(format!(
            "{field} = {value}: expected a finite number from -{MAX_PARAMETER} to {MAX_PARAMETER}"
        )))
    }
}

impl Normalisation {
    /// Every mean within [`MAX_PARAMETER`], every std within
    /// [`MIN_STD`]..=[`MAX_STD`]; the error names the field.
    fn check(&self, invalid: &dyn Fn(String) -> ModelLoadError) -> Result<(), ModelLoadError> {
        let means = indexed("input_mean", &self.input_mean)
            .chain(indexed("output_mean", &self.output_mean));
        for (name, i, value) in means {
            check_parameter(&format!("normalisation: {name}[{i}]"), value, invalid)?;
        }
        let stds =
            indexed("input_std", &self.input_std).chain(indexed("output_std", &self.output_std));
        for (name, i, value) in stds {
            if !(MIN_STD..=MAX_STD).contains(&value) {
                return Err(invalid(format!(
                    "normalisation: {name}[{i}] = {value}: expected {MIN_STD} to {MAX_STD}"
                )));
            }
        }
        Ok(())
    }
}

/// Every value of the field `name` with its index, for errors that name it.
fn indexed<'a>(
    name: &'static str,
    values: &'a [f32],
) -> impl Iterator<Item = (&'static str, usize, f32)> + 'a {
    values.iter().enumerate().map(move |(i, v)| (name, i, *v))
}

/// The `format` field of a model file.
pub const MODEL_FORMAT: &str = "dimrad-enhancement-network";
/// The model-file version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;

/// Why a model file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelLoadError {
    /// The file is not valid JSON of the model-file shape.
    #[error("{file}: not a model file: {message}")]
    Parse {
        /// The file's name.
        file: String,
        /// serde_json's message, with line and column.
        message: String,
    },
    /// The file parses but does not describe this network.
    #[error("{file}: {message}")]
    Invalid {
        /// The file's name.
        file: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    inputs: Vec<String>,
    outputs: Vec<String>,
    activation: String,
    normalisation: Normalisation,
    layers: Vec<LayerFile>,
    training: TrainingMetadata,
}

/// One layer as rows of weights (one row per output unit) and biases.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LayerFile {
    weights: Vec<Vec<f32>>,
    biases: Vec<f32>,
}

impl LayerFile {
    fn from_parts<const R: usize, const C: usize>(
        weights: &SMatrix<f32, R, C>,
        biases: &SVector<f32, R>,
    ) -> Self {
        Self {
            weights: (0..R)
                .map(|row| (0..C).map(|col| weights[(row, col)]).collect())
                .collect(),
            biases: biases.iter().copied().collect(),
        }
    }

    fn into_parts<const R: usize, const C: usize>(
        self,
        weights: &mut SMatrix<f32, R, C>,
        biases: &mut SVector<f32, R>,
        number: usize,
        invalid: &dyn Fn(String) -> ModelLoadError,
    ) -> Result<(), ModelLoadError> {
        let shape_ok = self.weights.len() == R
            && self.weights.iter().all(|row| row.len() == C)
            && self.biases.len() == R;
        if !shape_ok {
            return Err(invalid(format!(
                "layer {number}: expected {R} rows of {C} weights and {R} biases"
            )));
        }
        for (row, values) in self.weights.iter().enumerate() {
            for (col, value) in values.iter().enumerate() {
                check_parameter(
                    &format!("layer {number}: weights[{row}][{col}]"),
                    *value,
                    invalid,
                )?;
            }
        }
        for (row, value) in self.biases.iter().enumerate() {
            check_parameter(&format!("layer {number}: biases[{row}]"), *value, invalid)?;
        }
        for (row, values) in self.weights.iter().enumerate() {
            for (col, value) in values.iter().enumerate() {
                weights[(row, col)] = *value;
            }
        }
        biases.copy_from_slice(&self.biases);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped_model() -> serde_json::Value {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/dimrad_model.json"
        );
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    fn load(model: &serde_json::Value) -> Result<EnhancementNetwork, ModelLoadError> {
        EnhancementNetwork::from_json(&model.to_string(), "m.json")
    }

    #[test]
    fn tanh_is_within_two_in_ten_million_of_the_library_s() {
        let mut worst = 0.0f64;
        for i in -2_000_000..=2_000_000 {
            let x = i as f32 * 6e-6;
            worst = worst.max((f64::from(tanh(x)) - f64::from(x).tanh()).abs());
        }
        for x in [-1e30f32, -20.0, -10.0, 10.0, 20.0, f32::INFINITY] {
            assert_eq!(tanh(x), x.signum(), "{x}");
        }
        assert!(tanh(f32::NAN).is_nan());
        for x in [1e-30f32, 1e-7, 1e-4, 0.06] {
            let relative = (f64::from(tanh(x)) / f64::from(x).tanh() - 1.0).abs();
            assert!(relative < 1e-6, "{x}: relative error {relative}");
        }
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f32).to_bits());
        assert!(worst < 2e-7, "worst error {worst}");
    }

    #[test]
    fn a_weight_not_finite_as_f32_is_refused_naming_the_field() {
        assert!(load(&shipped_model()).is_ok());
        let mut model = shipped_model();
        model["layers"][0]["weights"][3][2] = serde_json::json!(1e39);
        assert_eq!(
            load(&model).unwrap_err().to_string(),
            "m.json: layer 1: weights[3][2] = inf: expected a finite number from -1000000 to 1000000"
        );
        let mut model = shipped_model();
        model["layers"][2]["biases"][1] = serde_json::json!(-3e6);
        assert!(load(&model)
            .unwrap_err()
            .to_string()
            .starts_with("m.json: layer 3: biases[1] = -3000000: expected"));
        // A NaN weight is written as null, which is no number.
        let mut model = shipped_model();
        model["layers"][1]["weights"][0][0] = serde_json::Value::Null;
        assert!(load(&model)
            .unwrap_err()
            .to_string()
            .starts_with("m.json: not a model file: invalid type: null, expected f32"));
    }

    #[test]
    fn a_normalisation_that_would_overflow_is_refused_naming_the_field() {
        let mut model = shipped_model();
        model["normalisation"]["input_std"][4] = serde_json::json!(1e-39);
        assert!(load(&model)
            .unwrap_err()
            .to_string()
            .starts_with("m.json: normalisation: input_std[4] = "),);
        let mut model = shipped_model();
        model["normalisation"]["output_mean"][0] = serde_json::json!(1e39);
        assert_eq!(
            load(&model).unwrap_err().to_string(),
            "m.json: normalisation: output_mean[0] = inf: expected a finite number from -1000000 to 1000000"
        );
    }

    #[test]
    fn parameters_at_the_limits_give_finite_outputs() {
        let mut model = shipped_model();
        for layer in 0..3 {
            let weights = model["layers"][layer]["weights"].as_array_mut().unwrap();
            for row in weights {
                for value in row.as_array_mut().unwrap() {
                    *value = serde_json::json!(MAX_PARAMETER);
                }
            }
            for value in model["layers"][layer]["biases"].as_array_mut().unwrap() {
                *value = serde_json::json!(-MAX_PARAMETER);
            }
        }
        model["normalisation"]["input_std"] = serde_json::json!([MIN_STD; INPUTS].to_vec());
        model["normalisation"]["output_std"] = serde_json::json!([MAX_STD; OUTPUTS].to_vec());
        model["normalisation"]["output_mean"] =
            serde_json::json!([MAX_PARAMETER; OUTPUTS].to_vec());
        let network = load(&model).unwrap();
        let correction = network.correction(&[1e3, -1e3, 1e3, 3.0, 500.0, -3.0]);
        assert!(correction.depth_cm.is_finite() && correction.height_cm.is_finite());
    }
}
