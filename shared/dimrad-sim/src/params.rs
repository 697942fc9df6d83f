//! Every parameter of the simulator with its documented default.
//!
//! One [`SimParams`] (plus a radar `.cfg` and a seed) fully determines a
//! recording. It (de)serialises with serde, so a simulation can be described
//! by a TOML or JSON document in which every field is optional:
//!
//! ```
//! use dimrad_sim::params::{Material, SimParams};
//!
//! let params: SimParams = toml::from_str(
//!     "[stairs]\ndepth_m = 0.28\nmaterial = \"wood\"\n[radar]\nsnr_db = 25.0\n",
//! )?;
//! assert_eq!(params.stairs.depth_m, 0.28);
//! assert_eq!(params.stairs.material, Material::Wood);
//! assert_eq!(params.stairs.height_m, SimParams::default().stairs.height_m);
//! # Ok::<(), toml::de::Error>(())
//! ```

use serde::{Deserialize, Serialize};

/// Everything that describes one simulated approach, by part of the model.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// The staircase geometry and its surroundings.
    pub stairs: StairParams,
    /// Scatterer strengths and their fluctuation.
    pub scattering: ScatteringParams,
    /// The walker's gait and the sensor mount.
    pub walker: WalkerParams,
    /// The radar front end beyond what the `.cfg` says.
    pub radar: RadarSimParams,
    /// The inertial sensor.
    pub imu: ImuParams,
    /// Another person walking in the scene; `None` (default) for none.
    pub person: Option<PersonParams>,
}

/// Surface material of the staircase; scales the scatterer strengths
/// (see [`Material::rcs_scale`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    /// Cast concrete: sharp edges, rough surface (reference, all scales 1).
    #[default]
    Concrete,
    /// Wooden steps, like the paper's lab stairs.
    Wood,
    /// Ceramic tiles: sharp, smooth, specular; weak diffuse return.
    Ceramic,
    /// Carpeted steps: rounded, absorbing edges; weakest returns.
    Carpet,
}

/// Radar cross-section multipliers of one material, by scatterer class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RcsScale {
    /// Convex nosing edges.
    pub nosing: f64,
    /// Concave tread–riser corners.
    pub corner: f64,
    /// Distributed scatterers along risers and treads.
    pub surface: f64,
}

impl Material {
    /// All materials, in a fixed order (datasets cycle through it).
    pub const ALL: [Material; 4] = [
        Material::Concrete,
        Material::Wood,
        Material::Ceramic,
        Material::Carpet,
    ];

    /// Power (RCS) multipliers of this material relative to concrete.
    pub fn rcs_scale(self) -> RcsScale {
        let (nosing, corner, surface) = match self {
            Material::Concrete => (1.0, 1.0, 1.0),
            Material::Wood => (0.8, 0.9, 0.7),
            Material::Ceramic => (1.2, 1.1, 0.4),
            Material::Carpet => (0.35, 0.5, 0.5),
        };
        RcsScale {
            nosing,
            corner,
            surface,
        }
    }

    /// The lowercase name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Material::Concrete => "concrete",
            Material::Wood => "wood",
            Material::Ceramic => "ceramic",
            Material::Carpet => "carpet",
        }
    }
}

/// A material name that is not one of [`Material::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown material {0:?}; expected concrete, wood, ceramic or carpet")]
pub struct UnknownMaterial(pub String);

impl std::str::FromStr for Material {
    type Err = UnknownMaterial;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Material::ALL
            .into_iter()
            .find(|material| material.name() == name)
            .ok_or_else(|| UnknownMaterial(name.to_owned()))
    }
}

/// Staircase geometry. World frame: sagittal plane, x forward (toward the
/// stairs), y up, the first riser at x = 0 and the floor at y = 0; the third
/// coordinate is lateral (left of the walker's plane).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StairParams {
    /// Number of risers N. Default 4. A staircase has at least 2
    /// ([`StairParams::is_staircase`]); 0 is a flat floor, 1 a single riser
    /// (with a large `height_m`, a wall): scenes without stairs to measure.
    pub steps: u32,
    /// Going (tread depth) d of the uniform steps, m. Default 0.30.
    pub depth_m: f64,
    /// Rise h of the uniform steps, m. Default 0.16.
    pub height_m: f64,
    /// The first step's depth minus d, m (outdoor stairs: up to ±0.01). Default 0.
    pub first_step_depth_delta_m: f64,
    /// The first step's height minus h, m (up to ±0.01). Default 0.
    pub first_step_height_delta_m: f64,
    /// Length of the top landing after the last riser, m; 0 for a top tread
    /// of depth d and nothing behind it. Default 1.0.
    pub landing_depth_m: f64,
    /// Surface material. Default concrete.
    pub material: Material,
    /// Lateral distance of a side wall from the radar's plane, m; `None`
    /// for no wall. Default `Some(0.6)`.
    pub side_wall_offset_m: Option<f64>,
    /// Where the floor (and its clutter) begins, x in m. Default −6.
    pub floor_start_m: f64,
}

impl StairParams {
    /// Whether the scene has a staircase to measure (two risers or more);
    /// only then does a recording get a `[truth]`.
    pub fn is_staircase(&self) -> bool {
        self.steps >= 2
    }
}

impl Default for StairParams {
    fn default() -> Self {
        Self {
            steps: 4,
            depth_m: 0.30,
            height_m: 0.16,
            first_step_depth_delta_m: 0.0,
            first_step_height_delta_m: 0.0,
            landing_depth_m: 1.0,
            material: Material::Concrete,
            side_wall_offset_m: Some(0.6),
            floor_start_m: -6.0,
        }
    }
}

/// Scatterer strengths (RCS, before the material scale) and their
/// fluctuation. The ranges the datasets draw from are in docs/simulator.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScatteringParams {
    /// Mean RCS of each convex nosing edge, m². Default 0.05.
    pub nosing_rcs_m2: f64,
    /// Mean RCS of each concave tread–riser corner, m². Default 0.08.
    pub corner_rcs_m2: f64,
    /// S.d. of each corner's and nosing's own RCS around its mean, dB, drawn
    /// once per scene (steps differ: wear, paint, the nosing's profile). Default 1.
    pub corner_rcs_spread_db: f64,
    /// RCS per metre of riser face (distributed over its height), m²/m. Default 0.02.
    pub riser_rcs_per_m: f64,
    /// RCS per metre of tread between the corners (distributed), m²/m. Default 0.02.
    pub tread_rcs_per_m: f64,
    /// Spacing of the distributed riser and tread scatterers, m. Default 0.03.
    pub surface_spacing_m: f64,
    /// RCS per metre of floor (clutter, exponentially distributed per point), m²/m. Default 0.01.
    pub floor_rcs_per_m: f64,
    /// Spacing of the floor clutter points, m. Default 0.1.
    pub floor_spacing_m: f64,
    /// Discrete strong scatterers on the floor before the stairs (a mat's
    /// edge, a threshold strip, a tile joint), at random places 0.2–3.5 m
    /// before the first riser. Default 0.
    pub floor_objects: u32,
    /// Mean RCS of each floor object (exponentially distributed), m². Default 0.02.
    pub floor_object_rcs_m2: f64,
    /// RCS of each point along the side wall's junction with floor and stairs, m². Default 0.003.
    pub wall_rcs_m2: f64,
    /// Spacing of the side-wall points, m. Default 0.2.
    pub wall_spacing_m: f64,
    /// Rician K factor of the nosings' frame-to-frame fluctuation: power of
    /// the steady part over the fluctuating part (0: Rayleigh; large: nearly
    /// steady; `inf`: steady). Default 20.
    pub nosing_k_factor: f64,
    /// Rician K factor of the concave corners' fluctuation. Default 20.
    pub corner_k_factor: f64,
    /// Rician K factor of every distributed scatterer (risers, treads,
    /// floor, wall, floor objects, a person). Default 0.5.
    pub distributed_k_factor: f64,
    /// Radar travel between frames over which the fluctuating part
    /// decorrelates, m: consecutive frames correlate by exp(−travel / this)
    /// (a few cm of stance keep it, a swing renews it); 0 for independent
    /// frames. Default 0.05.
    pub fluctuation_decorrelation_m: f64,
    /// Amplitude reflection coefficient ρ of the floor for the mirror-image
    /// multipath ghost of nosings and corners (two bounces: ghost power
    /// ρ⁴ below its corner, 16 dB at 0.4, 3 dB at 0.84); 0 disables the
    /// ghost. Default 0.4.
    pub floor_reflection: f64,
}

impl Default for ScatteringParams {
    fn default() -> Self {
        Self {
            nosing_rcs_m2: 0.05,
            corner_rcs_m2: 0.08,
            corner_rcs_spread_db: 1.0,
            riser_rcs_per_m: 0.02,
            tread_rcs_per_m: 0.02,
            surface_spacing_m: 0.03,
            floor_rcs_per_m: 0.01,
            floor_spacing_m: 0.1,
            floor_objects: 0,
            floor_object_rcs_m2: 0.02,
            wall_rcs_m2: 0.003,
            wall_spacing_m: 0.2,
            nosing_k_factor: 20.0,
            corner_k_factor: 20.0,
            distributed_k_factor: 0.5,
            fluctuation_decorrelation_m: 0.05,
            floor_reflection: 0.4,
        }
    }
}

/// A [`ScatteringParams`] field outside its domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("scattering.{field} = {value}: expected {expected}")]
pub struct InvalidScattering {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

/// Why [`ScatteringParams::with_overrides`] refused its table.
#[derive(Debug, thiserror::Error)]
pub enum ScatteringOverrideError {
    /// A key is unknown, or a value of the wrong type.
    #[error(transparent)]
    Table(toml::de::Error),
    /// The parameters to override could not be put in a table.
    #[error("the scattering parameters cannot be written as TOML")]
    Encode(#[source] toml::ser::Error),
    /// A value is outside its domain.
    #[error(transparent)]
    Invalid(#[from] InvalidScattering),
}

impl ScatteringParams {
    /// These parameters with the keys of `overrides` (a table of this
    /// struct's fields, as in a `[scattering]` section) written over them,
    /// checked as [`ScatteringParams::validate`] checks them; an unknown
    /// key or a value of the wrong type is an error naming it.
    pub fn with_overrides(&self, overrides: &toml::Table) -> Result<Self, ScatteringOverrideError> {
        let mut table = toml::Table::try_from(self).map_err(ScatteringOverrideError::Encode)?;
        table.extend(
            overrides
                .iter()
                .map(|(key, value)| (key.clone(), value.clone())),
        );
        let merged: Self = toml::Value::Table(table)
            .try_into()
            .map_err(ScatteringOverrideError::Table)?;
        merged.validate()?;
        Ok(merged)
    }

    /// Checks every field's domain: strengths, spreads, K factors and the
    /// decorrelation travel ≥ 0 (K may be infinite: no fluctuation), spacings
    /// > 0, the floor reflection in [0, 1].
    pub fn validate(&self) -> Result<(), InvalidScattering> {
        let non_negative = [
            ("nosing_rcs_m2", self.nosing_rcs_m2),
            ("corner_rcs_m2", self.corner_rcs_m2),
            ("corner_rcs_spread_db", self.corner_rcs_spread_db),
            ("riser_rcs_per_m", self.riser_rcs_per_m),
            ("tread_rcs_per_m", self.tread_rcs_per_m),
            ("floor_rcs_per_m", self.floor_rcs_per_m),
            ("floor_object_rcs_m2", self.floor_object_rcs_m2),
            ("wall_rcs_m2", self.wall_rcs_m2),
            (
                "fluctuation_decorrelation_m",
                self.fluctuation_decorrelation_m,
            ),
        ];
        let k_factors = [
            ("nosing_k_factor", self.nosing_k_factor),
            ("corner_k_factor", self.corner_k_factor),
            ("distributed_k_factor", self.distributed_k_factor),
        ];
        let positive = [
            ("surface_spacing_m", self.surface_spacing_m),
            ("floor_spacing_m", self.floor_spacing_m),
            ("wall_spacing_m", self.wall_spacing_m),
        ];
        let invalid = |field, value, expected| {
            Err(InvalidScattering {
                field,
                value,
                expected,
            })
        };
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return invalid(field, value, "a finite number ≥ 0");
            }
        }
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return invalid(field, value, "a finite number > 0");
            }
        }
        for (field, value) in k_factors {
            if value.is_nan() || value < 0.0 {
                return invalid(field, value, "a number ≥ 0 (inf: steady)");
            }
        }
        if !(0.0..=1.0).contains(&self.floor_reflection) {
            return invalid(
                "floor_reflection",
                self.floor_reflection,
                "a number in [0, 1]",
            );
        }
        Ok(())
    }
}

/// The walker, the gait and the sensor mount (conventions §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WalkerParams {
    /// Mount height h_i with the tibia vertical, m. Default 0.45.
    pub mount_height_m: f64,
    /// Mount tilt τ, degrees (γ = τ with the tibia vertical). Default −20.
    pub mount_tilt_deg: f64,
    /// Mean walking speed, m/s. Default 1.0.
    pub speed_mps: f64,
    /// Cadence, steps (both legs) per minute. Default 110.
    pub cadence_steps_per_min: f64,
    /// Share of the gait cycle the instrumented foot is on the ground. Default 0.6.
    pub stance_fraction: f64,
    /// Tibia inclination ψ at heel strike, degrees (positive: foot ahead of
    /// the knee, boresight up). Default +20.
    pub heel_strike_deg: f64,
    /// ψ at toe-off (end of stance), degrees. Default −35.
    pub toe_off_deg: f64,
    /// ψ at the peak knee flexion of swing, degrees. Default −55.
    pub swing_peak_deg: f64,
    /// Multiplies the whole ψ curve (gait amplitude). Default 1.
    pub amplitude_scale: f64,
    /// Peak lift of the ankle in swing, m. Default 0.05.
    pub foot_clearance_m: f64,
    /// Horizontal distance of the radar from the first riser at t = 0, m. Default 4.0.
    pub start_distance_m: f64,
    /// The recording ends when the radar is this close to the first riser, m. Default 0.5.
    pub end_distance_m: f64,
    /// Gait phase at t = 0 as a fraction of the cycle (0 = heel strike). Default 0.
    pub initial_phase: f64,
    /// Frames to record; `None` (default) for the whole approach.
    pub frames: Option<u32>,
}

impl Default for WalkerParams {
    fn default() -> Self {
        Self {
            mount_height_m: 0.45,
            mount_tilt_deg: -20.0,
            speed_mps: 1.0,
            cadence_steps_per_min: 110.0,
            stance_fraction: 0.6,
            heel_strike_deg: 20.0,
            toe_off_deg: -35.0,
            swing_peak_deg: -55.0,
            amplitude_scale: 1.0,
            foot_clearance_m: 0.05,
            start_distance_m: 4.0,
            end_distance_m: 0.5,
            initial_phase: 0.0,
            frames: None,
        }
    }
}

/// The radar front end: signal level, antenna, noise and channel errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadarSimParams {
    /// Per-sample SNR of a 1 m² scatterer on the boresight at
    /// `reference_range_m`, dB (signal amplitude² / complex noise power). Default 30.
    pub snr_db: f64,
    /// Range at which `snr_db` holds, m. Default 1.0.
    pub reference_range_m: f64,
    /// RMS of the complex thermal noise, ADC counts. Default 20.
    pub noise_rms_counts: f64,
    /// Add thermal noise (the signal level is set by `snr_db` regardless). Default true.
    pub thermal_noise: bool,
    /// Two-way amplitude pattern cos^q of the off-boresight angle: q. Default 2.
    pub pattern_exponent: f64,
    /// Scatterers nearer than this are ignored (near field), m. Default 0.1.
    pub min_range_m: f64,
    /// Gain error of each RX (channelCfg order), dB. Default 0.
    pub rx_gain_db: [f64; 4],
    /// Phase error of each RX, degrees. Default 0.
    pub rx_phase_deg: [f64; 4],
    /// Phase error of each TX (TX1, TX2, TX3), degrees. Default 0.
    pub tx_phase_deg: [f64; 3],
}

impl Default for RadarSimParams {
    fn default() -> Self {
        Self {
            snr_db: 30.0,
            reference_range_m: 1.0,
            noise_rms_counts: 20.0,
            thermal_noise: true,
            pattern_exponent: 2.0,
            min_range_m: 0.1,
            rx_gain_db: [0.0; 4],
            rx_phase_deg: [0.0; 4],
            tx_phase_deg: [0.0; 3],
        }
    }
}

/// The IMU on the radar plate (conventions §3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuParams {
    /// Sample rate, Hz. Default 200.
    pub rate_hz: f64,
    /// White noise s.d. of each accelerometer sample, m/s². Default 0.02.
    pub accel_noise_sd_mps2: f64,
    /// White noise s.d. of each gyroscope sample, rad/s. Default 0.002.
    pub gyro_noise_sd_radps: f64,
    /// S.d. of the constant accelerometer bias drawn per recording, m/s². Default 0.05.
    pub accel_bias_sd_mps2: f64,
    /// S.d. of the constant gyroscope bias drawn per recording, rad/s. Default 0.005.
    pub gyro_bias_sd_radps: f64,
    /// Accelerometer bias random walk, m/s² per √s. Default 0.002.
    pub accel_bias_walk_mps2_per_sqrt_s: f64,
    /// Gyroscope bias random walk, rad/s per √s. Default 0.0005.
    pub gyro_bias_walk_radps_per_sqrt_s: f64,
}

impl Default for ImuParams {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            accel_noise_sd_mps2: 0.02,
            gyro_noise_sd_radps: 0.002,
            accel_bias_sd_mps2: 0.05,
            gyro_bias_sd_radps: 0.005,
            accel_bias_walk_mps2_per_sqrt_s: 0.002,
            gyro_bias_walk_radps_per_sqrt_s: 0.0005,
        }
    }
}

/// Another person moving through the scene at constant velocity: a target
/// the stationary-target filter must reject.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PersonParams {
    /// Forward position at t = 0, m (world x). Default 2.5.
    pub start_x_m: f64,
    /// Forward velocity, m/s (negative: toward the walker). Default −1.0.
    pub velocity_mps: f64,
    /// Lateral offset from the radar's plane, m. Default 0.4.
    pub lateral_offset_m: f64,
    /// Heights of the body's scatterers (legs, hips, torso), m. Default 0.5, 0.9, 1.3.
    pub heights_m: Vec<f64>,
    /// RCS of each body scatterer, m². Default 0.3.
    pub rcs_m2: f64,
}

impl Default for PersonParams {
    fn default() -> Self {
        Self {
            start_x_m: 2.5,
            velocity_mps: -1.0,
            lateral_offset_m: 0.4,
            heights_m: vec![0.5, 0.9, 1.3],
            rcs_m2: 0.3,
        }
    }
}
