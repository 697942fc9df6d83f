//! DimRad's physics-faithful simulator: the laboratory every algorithm,
//! process and benchmark of DimRad is tested in until real recordings exist.
//!
//! It writes exactly the files a real setup records (conventions §3), so the
//! same tools read both, plus the ground truth of every frame.
//!
//! - [`params`]: every parameter with its documented default (serde).
//! - [`scene`]: staircase geometry, corners, scatterers, occlusion.
//! - [`gait`]: the walker, the tibia inclination, the radar's pose over time.
//! - [`radar`]: raw ADC synthesis of one frame (TDM MIMO, noise, ADC).
//! - [`imu`]: accelerometer and gyroscope samples with their errors.
//! - [`simulation`]: all of it on one clock, frame by frame, with the truth.
//! - [`live`]: the simulation as a live sensor (`[sim]`), approach after
//!   approach, for the readers' `sim` sources and the simulated IWR1642.
//! - [`recording`]: a simulation written as a recording directory.
//! - [`dataset`]: the paper's protocol, train and test splits.
//!
//! ```
//! use dimrad_sim::params::SimParams;
//! use dimrad_sim::recording::{stream_recording, RecordingSinks};
//! use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};
//!
//! let mut params = SimParams::default();
//! params.walker.frames = Some(3);
//! let mut sim = Simulation::new(DEFAULT_CFG, "default", &params, 42)?;
//! let (mut adc, mut imu, mut truth) = (Vec::new(), Vec::new(), Vec::new());
//! let summary = stream_recording(
//!     &mut sim,
//!     RecordingSinks { adc: &mut adc, imu: &mut imu, truth: &mut truth },
//! )?;
//! assert_eq!(adc.len(), 3 * 36_864);
//! assert_eq!(summary.imu_samples, 60);
//! assert_eq!(summary.clipped_values, 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod dataset;
pub mod gait;
pub mod imu;
pub mod live;
pub mod params;
pub mod radar;
pub mod recording;
pub mod scene;
pub mod simulation;
