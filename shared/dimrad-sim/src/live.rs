//! The simulator as a live sensor: the `[sim]` section of
//! `config/dimrad.toml` and [`LiveSimulation`], which every simulated source
//! (the radar reader's and the IMU reader's `sim` sources, the simulated
//! IWR1642) builds from it, so that they all simulate the same approach.
//!
//! A live simulation runs approach after approach (`loop = true`, the
//! default) on one clock: approach k starts at k · [`Simulation::duration_s`]
//! and repeats the same staircase with the speckle, noise and IMU streams of
//! `seed + k` ([`Simulation::restart_frames`], [`Simulation::restart_imu`]); approach 0 is exactly
//! `Simulation::new(cfg, .., params, seed)`. Its radar frames and IMU samples
//! are drawn independently (each reader draws only its own stream): the IMU
//! stream does not depend on the frames drawn, and vice versa.
//!
//! ```
//! use dimrad_sim::live::{LiveSimSettings, LiveSimulation};
//! use dimrad_sim::params::SimParams;
//! use dimrad_sim::simulation::DEFAULT_CFG;
//!
//! let settings = LiveSimSettings { frames: 2, ..LiveSimSettings::default() };
//! let params = settings.apply(SimParams::default());
//! let mut live = LiveSimulation::new(DEFAULT_CFG, "default", &params, &settings)?;
//! let mut cube = live.simulation().new_cube();
//! let times: Vec<f64> = (0..3)
//!     .map(|_| live.next_frame_into(cube.as_mut_slice()).unwrap().t_s)
//!     .collect();
//! assert_eq!(times, [0.0, 0.1, 0.2]); // the third frame starts approach 1
//! assert_eq!(live.next_imu_sample().unwrap().t_s, 0.0);
//! # Ok::<(), dimrad_sim::simulation::SimulationError>(())
//! ```

use std::path::{Path, PathBuf};

use dimrad_core::imu::ImuSample;
use dimrad_core::settings::{check_positive, check_range, InvalidSetting};
use num_complex::Complex;
use serde::Deserialize;
use thiserror::Error;

use crate::params::SimParams;
use crate::simulation::{Simulation, SimulationError};

/// `[sim]` of `config/dimrad.toml`: the live simulation that both readers'
/// `sim` sources run (one section, so that they cannot disagree).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveSimSettings {
    /// The radar profile the simulated radar runs.
    pub radar_cfg: PathBuf,
    /// A simulator parameter file (TOML, [`SimParams`]); empty for the
    /// defaults. `depth_cm` and `height_cm` override its stairs.
    pub params: PathBuf,
    /// Seed of every random draw (approach k uses `seed + k`).
    pub seed: u64,
    /// Tread depth of the simulated staircase, cm.
    pub depth_cm: f64,
    /// Riser height of the simulated staircase, cm.
    pub height_cm: f64,
    /// Frames per approach; 0 for the whole approach (start to end distance).
    pub frames: u32,
    /// Start the next approach after the last frame (false: stop).
    #[serde(rename = "loop")]
    pub loop_approaches: bool,
    /// Publish at the frame (IMU) period on CLOCK_MONOTONIC (false: as fast
    /// as possible).
    pub pace: bool,
    /// Pacing speed: 2 publishes twice as fast as the sensors would; the
    /// stream's times stay the simulation's (the latency bench's flat-out
    /// mode raises it step by step).
    pub speed: f64,
}

impl Default for LiveSimSettings {
    fn default() -> Self {
        Self {
            radar_cfg: PathBuf::from("config/iwr1642_dimrad.cfg"),
            params: PathBuf::new(),
            seed: 1,
            depth_cm: 30.0,
            height_cm: 16.0,
            frames: 0,
            loop_approaches: true,
            pace: true,
            speed: 1.0,
        }
    }
}

impl LiveSimSettings {
    /// Checks every key's range (a staircase of 1 to 200 cm, at most
    /// 100000 frames per approach, a speed above 0 and at most 1000); the
    /// error names the key below `[sim]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("depth_cm", self.depth_cm, 1.0, 200.0)?;
        check_range("height_cm", self.height_cm, 1.0, 200.0)?;
        check_range("frames", self.frames, 0, 100_000)?;
        check_positive("speed", self.speed, 1000.0)
    }

    /// `params` with this section's staircase and frame count.
    pub fn apply(&self, mut params: SimParams) -> SimParams {
        params.stairs.depth_m = self.depth_cm / 100.0;
        params.stairs.height_m = self.height_cm / 100.0;
        if self.frames > 0 {
            params.walker.frames = Some(self.frames);
        }
        params
    }

    /// Reads the radar profile and the parameter file and builds the
    /// simulation.
    pub fn open(&self) -> Result<LiveSimulation, LiveSimError> {
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(LiveSimError::Speed(self.speed));
        }
        let cfg_text = read(&self.radar_cfg)?;
        let params = if self.params.as_os_str().is_empty() {
            SimParams::default()
        } else {
            toml::from_str(&read(&self.params)?).map_err(|error| LiveSimError::Params {
                path: self.params.clone(),
                message: error.message().trim().to_owned(),
            })?
        };
        let source = self.radar_cfg.display().to_string();
        Ok(LiveSimulation::new(
            &cfg_text,
            &source,
            &self.apply(params),
            self,
        )?)
    }
}

fn read(path: &Path) -> Result<String, LiveSimError> {
    std::fs::read_to_string(path).map_err(|error| LiveSimError::Read {
        path: path.to_owned(),
        source: error,
    })
}

/// Why [`LiveSimSettings::open`] failed.
#[derive(Debug, Error)]
pub enum LiveSimError {
    /// The radar profile or the parameter file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The parameter file is not a valid [`SimParams`] document.
    #[error("{}: {message}", path.display())]
    Params {
        /// The file.
        path: PathBuf,
        /// TOML's message (names the key).
        message: String,
    },
    /// `[sim] speed` is not a positive number.
    #[error("[sim] speed = {0}: must be a positive number")]
    Speed(f64),
    /// The simulation cannot be set up with these parameters.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
}

/// The next radar frame of a live simulation, before it is synthesized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDue {
    /// Frame index since the start of the live simulation (over approaches).
    pub index: u64,
    /// Frame start on the live clock (0 = start of approach 0), s.
    pub t_s: f64,
}

/// A radar frame of a live simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveFrame {
    /// Frame index since the start of the live simulation (over approaches).
    pub index: u64,
    /// Frame start on the live clock (0 = start of approach 0), s.
    pub t_s: f64,
    /// I/Q values the ADC clipped in this frame.
    pub clipped_values: u64,
}

/// Approach after approach of one [`Simulation`], as a live sensor delivers
/// them; the radar frames and the IMU samples are two independent streams
/// on one clock. Allocates nothing after [`LiveSimulation::new`].
#[derive(Debug)]
pub struct LiveSimulation {
    simulation: Simulation,
    /// The approach the radar frames are in.
    frames_approach: u64,
    /// The approach the IMU samples are in (each stream rolls over on its
    /// own, so drawing one never moves the other).
    imu_approach: u64,
    seed: u64,
    loop_approaches: bool,
    frames_per_approach: u64,
}

impl LiveSimulation {
    /// The live simulation of `params` (already [`LiveSimSettings::apply`]'d)
    /// with the radar of `cfg_text` (`source` names it in errors) and the seed
    /// and looping of `settings`.
    pub fn new(
        cfg_text: &str,
        source: &str,
        params: &SimParams,
        settings: &LiveSimSettings,
    ) -> Result<Self, SimulationError> {
        let simulation = Simulation::new(cfg_text, source, params, settings.seed)?;
        Ok(Self {
            frames_per_approach: u64::from(simulation.frame_count()),
            simulation,
            frames_approach: 0,
            imu_approach: 0,
            seed: settings.seed,
            loop_approaches: settings.loop_approaches,
        })
    }

    /// The simulation (its configuration, scene and gait are those of
    /// every approach).
    pub fn simulation(&self) -> &Simulation {
        &self.simulation
    }

    /// The frame [`LiveSimulation::next_frame_into`] synthesizes next (its
    /// index and start on the live clock, so a caller can wait until it is
    /// due); `None` once a non-looping simulation ended.
    pub fn next_frame_due(&mut self) -> Option<FrameDue> {
        if self.simulation.next_frame_t_s().is_none() {
            if !self.loop_approaches {
                return None;
            }
            self.frames_approach += 1;
            self.simulation
                .restart_frames(self.seed.wrapping_add(self.frames_approach));
        }
        let t_s = self.simulation.next_frame_t_s()?;
        let frame = u64::from(self.simulation.frames_synthesized());
        Some(FrameDue {
            index: self.frames_approach * self.frames_per_approach + frame,
            t_s: self.approach_start_s(self.frames_approach) + t_s,
        })
    }

    /// Synthesizes the next radar frame into `samples` (`[chirp][rx][sample]`,
    /// e.g. straight into a shared-memory payload); `None` once a
    /// non-looping simulation ended.
    ///
    /// # Panics
    /// If `samples` does not hold exactly one frame of the configuration.
    pub fn next_frame_into(&mut self, samples: &mut [Complex<i16>]) -> Option<LiveFrame> {
        let due = self.next_frame_due()?;
        let frame = self.simulation.next_frame_into(samples)?;
        Some(LiveFrame {
            index: due.index,
            t_s: due.t_s,
            clipped_values: frame.clipped_values,
        })
    }

    /// The next IMU sample, its `t_s` on the live clock; `None` once a
    /// non-looping simulation ended. An approach's samples are those before
    /// its end, as in a recording's `imu.csv`.
    pub fn next_imu_sample(&mut self) -> Option<ImuSample> {
        // The margin keeps a sample that falls on the end (in exact
        // arithmetic) in the next approach, as `stream_recording` does.
        if self.simulation.next_imu_t_s() >= self.simulation.duration_s() - 1e-9 {
            if !self.loop_approaches {
                return None;
            }
            self.imu_approach += 1;
            self.simulation
                .restart_imu(self.seed.wrapping_add(self.imu_approach));
        }
        let mut sample = self.simulation.next_imu_sample();
        sample.t_s += self.approach_start_s(self.imu_approach);
        Some(sample)
    }

    fn approach_start_s(&self, approach: u64) -> f64 {
        approach as f64 * self.simulation.duration_s()
    }
}
