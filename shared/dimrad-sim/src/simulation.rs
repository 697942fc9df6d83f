//! One simulated approach, frame by frame: the scene, the gait, the radar
//! and the IMU driven together on one clock (0 = start of frame 0), with the
//! ground truth of every frame.
//!
//! Every random draw comes from a ChaCha generator seeded with the seed, one
//! stream per component (scene, speckle, thermal noise, IMU), so equal seeds
//! give equal recordings and changing one component leaves the others' draws
//! unchanged.
//!
//! ```
//! use dimrad_sim::params::SimParams;
//! use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};
//!
//! let mut params = SimParams::default();
//! params.walker.frames = Some(2);
//! let mut sim = Simulation::new(DEFAULT_CFG, "iwr1642_dimrad.cfg", &params, 7)?;
//! let mut cube = sim.new_cube();
//! let truth = sim.next_frame(&mut cube).unwrap();
//! assert_eq!(truth.frame, 0);
//! assert!(sim.next_frame(&mut cube).is_some());
//! assert!(sim.next_frame(&mut cube).is_none());
//! let imu = sim.next_imu_sample();
//! assert_eq!(imu.t_s, 0.0);
//! # Ok::<(), dimrad_sim::simulation::SimulationError>(())
//! ```

use dimrad_core::dca1000::RawCube;
use dimrad_core::radar_config::{CfgError, RadarConfig};
use num_complex::Complex;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::gait::{Gait, GaitError, RadarPose, Trajectory};
use dimrad_core::imu::ImuSample;

use crate::imu::ImuSimulator;
use crate::params::{InvalidScattering, ScatteringParams, SimParams};
use crate::radar::{AdcSynthesizer, Echo, SynthesizerError};
use crate::scene::{Corner, CornerKind, ScattererKind, Scene};

/// The default radar profile (paper Table I), `config/iwr1642_dimrad.cfg`.
pub const DEFAULT_CFG: &str = include_str!("../../../config/iwr1642_dimrad.cfg");

/// Random streams of one seed, one per component.
#[derive(Debug, Clone, Copy)]
enum Stream {
    Scene = 0,
    Speckle = 1,
    Noise = 2,
    Imu = 3,
}

fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// Why a [`Simulation`] could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// The `.cfg` text does not parse.
    #[error(transparent)]
    Cfg(#[from] CfgError),
    /// The radar front end cannot be built for this configuration.
    #[error(transparent)]
    Radar(#[from] SynthesizerError),
    /// The walker parameters are invalid.
    #[error(transparent)]
    Gait(#[from] GaitError),
    /// A non-positive step dimension (with steps).
    #[error("the scene needs positive step dimensions when it has steps")]
    Stairs,
    /// A scattering parameter outside its domain.
    #[error(transparent)]
    Scattering(#[from] InvalidScattering),
}

/// A corner as the radar sees it in one frame (truth.jsonl).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CornerTruth {
    /// Nosing or concave.
    pub kind: CornerKind,
    /// Its riser, 1 = the first.
    pub step: u32,
    /// Range from the radar, m.
    pub range_m: f64,
    /// Angle of arrival θ from the boresight, degrees, positive up.
    pub angle_deg: f64,
    /// Forward offset from the radar, r cos(γ + θ), m.
    pub x_m: f64,
    /// Vertical offset from the radar, r sin(γ + θ) (negative below), m.
    pub y_m: f64,
    /// World position (first riser at x = 0, floor at y = 0), m.
    pub world_m: [f64; 2],
    /// In the radar's line of sight and in front of it.
    pub visible: bool,
}

/// The ground truth of one radar frame (one line of truth.jsonl; it reads
/// back with serde).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Frame index, from 0.
    pub frame: u32,
    /// Frame start, s.
    pub t_s: f64,
    /// Boresight inclination γ, degrees.
    pub gamma_deg: f64,
    /// Tibia inclination ψ = γ − τ, degrees.
    pub tibia_deg: f64,
    /// Radar height above the floor, cm.
    pub radar_height_cm: f64,
    /// Radar world position (x forward from the first riser, y up), m.
    pub radar_position_m: [f64; 2],
    /// Whether the instrumented foot is on the ground.
    pub stance: bool,
    /// I/Q values clipped by the ADC in this frame.
    pub clipped_values: u64,
    /// Horizontal distance from the radar to the face of the first riser
    /// (world x = 0), m: the first riser's `x_m`; `None` without a riser
    /// (`steps = 0`). Negative once the radar is past it.
    pub distance_to_riser_m: Option<f64>,
    /// The first riser's two corners (also in `corners`, as step 1).
    pub first_riser: Option<RiserTruth>,
    /// Every stair corner.
    pub corners: Vec<CornerTruth>,
}

/// The two corners of one riser as the radar sees them in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RiserTruth {
    /// The concave corner at its foot (for the first riser: on the floor).
    pub concave: CornerTruth,
    /// The nosing at its top.
    pub nosing: CornerTruth,
}

/// What [`Simulation::next_frame_into`] synthesized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthesizedFrame {
    /// Frame index, from 0.
    pub frame: u32,
    /// Frame start, s.
    pub t_s: f64,
    /// I/Q values clipped by the ADC in this frame.
    pub clipped_values: u64,
}

/// One approach toward one staircase.
#[derive(Debug)]
pub struct Simulation {
    config: RadarConfig,
    params: SimParams,
    scene: Scene,
    gait: Gait,
    synthesizer: AdcSynthesizer,
    imu: ImuSimulator<ChaCha8Rng>,
    speckle_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    frame_period_s: f64,
    frame_count: u32,
    next_frame: u32,
    echoes: Vec<Echo>,
    /// Each scatterer's fluctuating part d (unit complex Gaussian).
    fluctuation: Vec<Complex<f64>>,
    /// Where the radar was at the last frame's start (`None` before frame 0).
    last_position_m: Option<[f64; 2]>,
}

impl Simulation {
    /// Sets up the approach of `params` for the radar configured by
    /// `cfg_text` (`source` names it in errors), with all randomness drawn
    /// from `seed`.
    pub fn new(
        cfg_text: &str,
        source: &str,
        params: &SimParams,
        seed: u64,
    ) -> Result<Simulation, SimulationError> {
        let stairs = &params.stairs;
        let scattering = &params.scattering;
        scattering.validate()?;
        let steps = [
            stairs.depth_m,
            stairs.height_m,
            stairs.depth_m + stairs.first_step_depth_delta_m,
            stairs.height_m + stairs.first_step_height_delta_m,
        ];
        let positive = |v: &f64| v.is_finite() && *v > 0.0;
        if stairs.steps > 0 && !steps.iter().all(positive) {
            return Err(SimulationError::Stairs);
        }
        let config = RadarConfig::parse(cfg_text, source)?;
        let synthesizer = AdcSynthesizer::new(&config, &params.radar)?;
        let gait = Gait::new(&params.walker)?;
        let scene = Scene::new(
            stairs,
            scattering,
            params.person.as_ref(),
            &mut stream_rng(seed, Stream::Scene),
        );
        let frame_period_s = config.derived().frame_period_s;
        let frame_count = params.walker.frames.unwrap_or_else(|| {
            (gait.approach_duration_s() / frame_period_s)
                .ceil()
                .max(1.0) as u32
        });
        Ok(Simulation {
            imu: ImuSimulator::new(&params.imu, stream_rng(seed, Stream::Imu)),
            speckle_rng: stream_rng(seed, Stream::Speckle),
            noise_rng: stream_rng(seed, Stream::Noise),
            echoes: Vec::with_capacity(scene.scatterers().len()),
            fluctuation: vec![Complex::new(0.0, 0.0); scene.scatterers().len()],
            last_position_m: None,
            config,
            params: params.clone(),
            scene,
            gait,
            synthesizer,
            frame_period_s,
            frame_count,
            next_frame: 0,
        })
    }

    /// The parsed radar configuration.
    pub fn config(&self) -> &RadarConfig {
        &self.config
    }

    /// The parameters the simulation was built from.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The walker's gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// Frames in the recording.
    pub fn frame_count(&self) -> u32 {
        self.frame_count
    }

    /// Time between frame starts (frameCfg periodicity), s.
    pub fn frame_period_s(&self) -> f64 {
        self.frame_period_s
    }

    /// Length of the recording, frame_count · frame period, s.
    pub fn duration_s(&self) -> f64 {
        f64::from(self.frame_count) * self.frame_period_s
    }

    /// A zeroed cube of this configuration's raw frame layout.
    pub fn new_cube(&self) -> RawCube {
        RawCube::new(self.synthesizer.layout())
    }

    /// Synthesizes the next frame into `cube` and returns its truth; `None`
    /// after the last frame.
    ///
    /// # Panics
    /// If `cube` was not made by [`Simulation::new_cube`] (another layout).
    pub fn next_frame(&mut self, cube: &mut RawCube) -> Option<FrameTruth> {
        assert_eq!(
            cube.layout(),
            self.synthesizer.layout(),
            "cube of another layout"
        );
        let frame = self.next_frame_into(cube.as_mut_slice())?;
        let pose = self.gait.pose(frame.t_s);
        let tilt_deg = self.params.walker.mount_tilt_deg;
        let corners: Vec<CornerTruth> = self
            .scene
            .corners()
            .iter()
            .map(|corner| self.corner_truth(pose, corner))
            .collect();
        let first_riser = first_riser(&corners);
        Some(FrameTruth {
            frame: frame.frame,
            t_s: frame.t_s,
            gamma_deg: pose.gamma_rad.to_degrees(),
            tibia_deg: pose.gamma_rad.to_degrees() - tilt_deg,
            radar_height_cm: pose.position_m[1] * 100.0,
            radar_position_m: pose.position_m,
            stance: self.gait.is_stance(frame.t_s),
            clipped_values: frame.clipped_values,
            distance_to_riser_m: first_riser.map(|riser| riser.concave.x_m),
            first_riser,
            corners,
        })
    }

    /// Synthesizes the next frame into `samples` (`[chirp][rx][sample]`, the
    /// [`RawCube`] layout, e.g. a shared-memory payload) without building its
    /// truth; `None` after the last frame. Allocates nothing: the per-frame
    /// path of a live simulated sensor.
    ///
    /// # Panics
    /// If `samples` does not hold exactly one frame of this configuration.
    pub fn next_frame_into(&mut self, samples: &mut [Complex<i16>]) -> Option<SynthesizedFrame> {
        if self.next_frame >= self.frame_count {
            return None;
        }
        let frame = self.next_frame;
        self.next_frame += 1;
        let t_s = f64::from(frame) * self.frame_period_s;
        let pose = self.gait.pose(t_s);
        self.collect_echoes(pose, t_s);
        let stats = self.synthesizer.synthesize_into(
            t_s,
            &self.gait,
            &self.echoes,
            &mut self.noise_rng,
            samples,
        );
        Some(SynthesizedFrame {
            frame,
            t_s,
            clipped_values: stats.clipped_values,
        })
    }

    /// Frames synthesized since the start (or the last
    /// [`Simulation::restart_frames`]): the index of the next frame.
    pub fn frames_synthesized(&self) -> u32 {
        self.next_frame
    }

    /// Start time of the frame [`Simulation::next_frame`] synthesizes next,
    /// s; `None` after the last frame.
    pub fn next_frame_t_s(&self) -> Option<f64> {
        (self.next_frame < self.frame_count)
            .then(|| f64::from(self.next_frame) * self.frame_period_s)
    }

    /// Starts the radar frames again from frame 0 over the same staircase
    /// (the scene stays as [`Simulation::new`] drew it), with the speckle and
    /// thermal noise drawn from `seed`: the next approach of a looping live
    /// simulation. After `new(.., s)`, `restart_frames(s)` repeats the frames
    /// exactly. The IMU stream is not touched. Allocates nothing.
    pub fn restart_frames(&mut self, seed: u64) {
        self.speckle_rng = stream_rng(seed, Stream::Speckle);
        self.noise_rng = stream_rng(seed, Stream::Noise);
        self.next_frame = 0;
        self.last_position_m = None;
    }

    /// Starts the IMU samples again from t = 0 with the sensor errors drawn
    /// from `seed` (the IMU side of [`Simulation::restart_frames`]). The
    /// radar frames are not touched. Allocates nothing.
    pub fn restart_imu(&mut self, seed: u64) {
        self.imu = ImuSimulator::new(&self.params.imu, stream_rng(seed, Stream::Imu));
    }

    /// The next IMU sample (sample i at i / rate on the frame clock).
    pub fn next_imu_sample(&mut self) -> ImuSample {
        self.imu.next_sample(&self.gait).to_sample()
    }

    /// Time of the IMU sample [`Simulation::next_imu_sample`] returns next, s.
    pub fn next_imu_t_s(&self) -> f64 {
        self.imu.next_t_s()
    }

    /// The visible scatterers at the frame start, each with this frame's
    /// Rician fluctuation: amplitude √σ e^{jφ} (√(K/(K+1)) + d/√(K+1)) with
    /// d a unit complex Gaussian that keeps exp(−travel / decorrelation) of
    /// its last frame's value (the radar's travel since the last frame).
    fn collect_echoes(&mut self, pose: RadarPose, t_s: f64) {
        let scattering = &self.params.scattering;
        let correlation = match self.last_position_m {
            Some(last_m) if scattering.fluctuation_decorrelation_m > 0.0 => {
                let travel_m =
                    (pose.position_m[0] - last_m[0]).hypot(pose.position_m[1] - last_m[1]);
                (-travel_m / scattering.fluctuation_decorrelation_m).exp()
            }
            _ => 0.0,
        };
        let renewal = (1.0 - correlation * correlation).sqrt();
        self.last_position_m = Some(pose.position_m);
        self.echoes.clear();
        for (scatterer, fluctuation) in self.scene.scatterers().iter().zip(&mut self.fluctuation) {
            // Drawn for every scatterer, visible or not, so the stream does
            // not depend on the geometry.
            let re: f64 = StandardNormal.sample(&mut self.speckle_rng);
            let im: f64 = StandardNormal.sample(&mut self.speckle_rng);
            *fluctuation = *fluctuation * correlation
                + Complex::new(re, im) * (renewal * std::f64::consts::FRAC_1_SQRT_2);
            let position_m = scatterer.position_at(t_s);
            if !self
                .scene
                .is_visible(pose.position_m, scatterer, position_m)
            {
                continue;
            }
            let k_factor = k_factor(scattering, scatterer.kind);
            let relative = if k_factor.is_infinite() {
                Complex::new(1.0, 0.0)
            } else {
                (k_factor / (k_factor + 1.0)).sqrt() + *fluctuation / (k_factor + 1.0).sqrt()
            };
            self.echoes.push(Echo {
                position_m,
                velocity_mps: scatterer.velocity_mps,
                amplitude: Complex::from_polar(scatterer.rcs_m2.sqrt(), scatterer.phase_rad)
                    * relative,
            });
        }
    }

    /// A corner's range, angle and offsets from the radar at `pose`.
    fn corner_truth(&self, pose: RadarPose, corner: &Corner) -> CornerTruth {
        let [x_m, y_m] = [
            corner.position_m[0] - pose.position_m[0],
            corner.position_m[1] - pose.position_m[1],
        ];
        let range_m = x_m.hypot(y_m);
        let off_rad = y_m.atan2(x_m) - pose.gamma_rad;
        let angle_rad = off_rad.sin().atan2(off_rad.cos());
        CornerTruth {
            kind: corner.kind,
            step: corner.step,
            range_m,
            angle_deg: angle_rad.to_degrees(),
            x_m,
            y_m,
            world_m: corner.position_m,
            visible: angle_rad.cos() > 0.0
                && self.scene.line_of_sight(pose.position_m, corner.position_m),
        }
    }
}

/// The concave corner and the nosing of step 1 among `corners`.
fn first_riser(corners: &[CornerTruth]) -> Option<RiserTruth> {
    let find = |kind: CornerKind| {
        corners
            .iter()
            .find(|corner| corner.step == 1 && corner.kind == kind)
            .copied()
    };
    Some(RiserTruth {
        concave: find(CornerKind::Concave)?,
        nosing: find(CornerKind::Nosing)?,
    })
}

/// The Rician K factor of a scatterer's fluctuation class.
fn k_factor(scattering: &ScatteringParams, kind: ScattererKind) -> f64 {
    match kind {
        ScattererKind::Corner(CornerKind::Nosing)
        | ScattererKind::FloorGhost(CornerKind::Nosing) => scattering.nosing_k_factor,
        ScattererKind::Corner(CornerKind::Concave)
        | ScattererKind::FloorGhost(CornerKind::Concave) => scattering.corner_k_factor,
        ScattererKind::Surface
        | ScattererKind::Floor
        | ScattererKind::Wall
        | ScattererKind::Person => scattering.distributed_k_factor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A staircase whose only non-zero scatterer is the first riser's
    /// concave corner (1 m², spread 0), fluctuating with `k_factor`.
    fn one_corner(k_factor: f64, decorrelation_m: f64) -> Simulation {
        let mut params = SimParams::default();
        params.stairs.steps = 2;
        params.stairs.side_wall_offset_m = None;
        let s = &mut params.scattering;
        (s.nosing_rcs_m2, s.corner_rcs_m2, s.corner_rcs_spread_db) = (0.0, 1.0, 0.0);
        (s.riser_rcs_per_m, s.tread_rcs_per_m, s.floor_rcs_per_m) = (0.0, 0.0, 0.0);
        s.floor_reflection = 0.0;
        s.corner_k_factor = k_factor;
        s.fluctuation_decorrelation_m = decorrelation_m;
        Simulation::new(DEFAULT_CFG, "default", &params, 3).unwrap()
    }

    /// The first concave corner's echo amplitude over `frames` frames, the
    /// radar stepping `travel_m` back and forth between frames.
    fn corner_amplitudes(sim: &mut Simulation, frames: usize, travel_m: f64) -> Vec<Complex<f64>> {
        let start = sim.gait.pose(0.0);
        (0..frames)
            .map(|frame| {
                let mut pose = start;
                pose.position_m[0] += travel_m * (frame % 2) as f64;
                sim.collect_echoes(pose, 0.0);
                let echo = sim
                    .echoes
                    .iter()
                    .find(|e| e.position_m == [0.0; 3])
                    .unwrap();
                echo.amplitude
            })
            .collect()
    }

    /// Mean of |a|² and the variance of |a|² over its squared mean.
    fn power_moments(amplitudes: &[Complex<f64>]) -> (f64, f64) {
        let n = amplitudes.len() as f64;
        let mean = amplitudes.iter().map(|a| a.norm_sqr()).sum::<f64>() / n;
        let variance = amplitudes
            .iter()
            .map(|a| (a.norm_sqr() - mean).powi(2))
            .sum::<f64>()
            / n;
        (mean, variance / (mean * mean))
    }

    #[test]
    fn a_scattering_parameter_outside_its_domain_is_named() {
        for (toml_text, expected) in [
            (
                "corner_k_factor = -1.0",
                "scattering.corner_k_factor = -1: expected a number ≥ 0",
            ),
            (
                "floor_reflection = 1.5",
                "scattering.floor_reflection = 1.5: expected a number in [0, 1]",
            ),
            (
                "surface_spacing_m = 0.0",
                "scattering.surface_spacing_m = 0: expected a finite number > 0",
            ),
            (
                "tread_rcs_per_m = nan",
                "scattering.tread_rcs_per_m = NaN: expected a finite number ≥ 0",
            ),
        ] {
            let params: SimParams =
                toml::from_str(&format!("[scattering]\n{toml_text}\n")).unwrap();
            let error = Simulation::new(DEFAULT_CFG, "default", &params, 1).unwrap_err();
            assert!(error.to_string().starts_with(expected), "{error}");
        }
        let steady: SimParams = toml::from_str("[scattering]\nnosing_k_factor = inf\n").unwrap();
        assert!(Simulation::new(DEFAULT_CFG, "default", &steady, 1).is_ok());
    }

    #[test]
    fn rician_fluctuation_keeps_the_mean_power_and_has_its_k_factor() {
        // Var|a|² / (E|a|²)² = (1 + 2K) / (1 + K)²: 1 for Rayleigh, 7/16 at K = 3.
        for (k_factor, expected) in [(0.0, 1.0), (3.0, 7.0 / 16.0)] {
            let mut sim = one_corner(k_factor, 0.0);
            let (mean, spread) = power_moments(&corner_amplitudes(&mut sim, 20_000, 0.0));
            assert!((mean - 1.0).abs() < 0.04, "K {k_factor}: mean power {mean}");
            assert!((spread - expected).abs() < 0.08, "K {k_factor}: {spread}");
        }
        let mut steady = one_corner(f64::INFINITY, 0.0);
        let amplitudes = corner_amplitudes(&mut steady, 10, 0.1);
        assert!(amplitudes.iter().all(|a| *a == amplitudes[0]));
        assert!((amplitudes[0].norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_fluctuation_decorrelates_with_the_radar_s_travel() {
        let correlation = |travel_m: f64| {
            let mut sim = one_corner(0.0, 0.1);
            let a = corner_amplitudes(&mut sim, 20_000, travel_m);
            let sum: Complex<f64> = a.windows(2).map(|w| w[1] * w[0].conj()).sum();
            let power: f64 = a.iter().map(|a| a.norm_sqr()).sum();
            sum.norm() / power
        };
        // exp(−travel / 0.1 m): standing still keeps it, 10 cm keeps 37 %, 50 cm renews it.
        assert!(correlation(0.0) > 0.999);
        assert!((correlation(0.1) - (-1f64).exp()).abs() < 0.03);
        assert!(correlation(0.5) < 0.03);
    }
}
