//! DimRad's per-frame chain and the replay of recordings through it.
//!
//! [`FramePipeline`] is what the live DSP worker runs for every radar frame
//! and what `dimrad replay`, `dimrad train` and `dimrad eval` run offline:
//! IMU samples in, radar frames (raw cubes or the chip's point clouds) in,
//! targets and stair estimates out. [`replay`] drives it from a recording
//! directory with the same rule the live worker follows (a frame sees the IMU
//! samples taken up to its acquisition time), so offline results are the
//! live system's results.

mod config;
pub mod evaluation;
mod frame;
pub mod replay;
pub mod state;

pub use config::{ImuHistoryConfig, PipelineConfig, MAX_IMU_HISTORY};
pub use frame::{point_targets, FramePipeline, FrameResult, PipelineBuildError};
