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
use serde::Serialize;

use crate::gait::{Gait, GaitError, RadarPose, Trajectory};
use dimrad_core::imu::ImuSample;

use crate::imu::ImuSimulator;
use crate::params::SimParams;
use crate::radar::{AdcSynthesizer, Echo, SynthesizerError};
use crate::scene::{Corner, CornerKind, Scene};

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
    /// A non-positive step dimension (with steps) or spacing.
    #[error("the scene needs positive step dimensions (when it has steps) and positive spacings")]
    Stairs,
}

/// A corner as the radar sees it in one frame (truth.jsonl).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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

/// The ground truth of one radar frame (one line of truth.jsonl).
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// Every stair corner.
    pub corners: Vec<CornerTruth>,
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
        let spacings = [
            scattering.surface_spacing_m,
            scattering.floor_spacing_m,
            scattering.wall_spacing_m,
        ];
        let steps = [
            stairs.depth_m,
            stairs.height_m,
            stairs.depth_m + stairs.first_step_depth_delta_m,
            stairs.height_m + stairs.first_step_height_delta_m,
        ];
        let positive = |v: &f64| v.is_finite() && *v > 0.0;
        if !spacings.iter().all(positive) || (stairs.steps > 0 && !steps.iter().all(positive)) {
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
        Some(FrameTruth {
            frame: frame.frame,
            t_s: frame.t_s,
            gamma_deg: pose.gamma_rad.to_degrees(),
            tibia_deg: pose.gamma_rad.to_degrees() - tilt_deg,
            radar_height_cm: pose.position_m[1] * 100.0,
            radar_position_m: pose.position_m,
            stance: self.gait.is_stance(frame.t_s),
            clipped_values: frame.clipped_values,
            corners: self
                .scene
                .corners()
                .iter()
                .map(|corner| self.corner_truth(pose, corner))
                .collect(),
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
    /// speckle (amplitude and phase fluctuation).
    fn collect_echoes(&mut self, pose: RadarPose, t_s: f64) {
        let scattering = &self.params.scattering;
        self.echoes.clear();
        for scatterer in self.scene.scatterers() {
            let (amplitude_sd, phase_sd_rad) = if scatterer.kind.is_dominant() {
                (
                    scattering.dominant_amplitude_sd,
                    scattering.dominant_phase_sd_rad,
                )
            } else {
                (
                    scattering.distributed_amplitude_sd,
                    scattering.distributed_phase_sd_rad,
                )
            };
            // Drawn for every scatterer, visible or not, so the stream does
            // not depend on the geometry.
            let amplitude_noise: f64 = StandardNormal.sample(&mut self.speckle_rng);
            let phase_noise: f64 = StandardNormal.sample(&mut self.speckle_rng);
            let position_m = scatterer.position_at(t_s);
            if !self
                .scene
                .is_visible(pose.position_m, scatterer, position_m)
            {
                continue;
            }
            let magnitude =
                scatterer.rcs_m2.sqrt() * (1.0 + amplitude_sd * amplitude_noise).max(0.0);
            self.echoes.push(Echo {
                position_m,
                velocity_mps: scatterer.velocity_mps,
                amplitude: Complex::from_polar(
                    magnitude,
                    scatterer.phase_rad + phase_sd_rad * phase_noise,
                ),
            });
        }
    }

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
