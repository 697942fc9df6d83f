//! The DSP/dimensioning worker process (`dimrad-dsp-worker`): reads radar
//! frames (raw cubes or point clouds) and IMU samples over iceoryx2, runs
//! each frame through `dimrad_pipeline::FramePipeline` — the code path of
//! `dimrad replay` — and publishes a [`dimrad_ipc::events::StairEvent`] and
//! the frame's [`dimrad_ipc::events::StairTargets`] (docs/running.md).
//!
//! - [`settings`]: `[dsp_worker]` of `config/dimrad.toml`.
//! - [`run`]: start-up (radar configuration, model, chain, ports), then the
//!   event-driven loop until SIGINT/SIGTERM, returning a [`WorkerSummary`].
//!
//! Live equals replay: a frame acquired at t is processed with exactly the
//! IMU samples taken at or before t. Samples that arrive early wait in a
//! preallocated queue; a frame waits (bounded) until an IMU sample taken at
//! or after its time has arrived, so that a sample still in flight is not
//! missed.

pub mod cli;
mod clock;
mod event;
mod imu_queue;
mod imu_watch;
mod input;
mod log_limit;
mod schedule;
pub use dimrad_settings::dsp_worker as settings;
mod types;
mod worker;

use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_dimensioning::pipeline::Mount;
use dimrad_ipc::payload::{PointCloudFrame, RadarCubeFrame};
use dimrad_ipc::Ipc;
use dimrad_pipeline::{FramePipeline, PipelineConfig};
use dimrad_recording::worker_state::WorkerStateFile;
use dimrad_settings::radar_cfg::read_radar_cfg;

pub use settings::{DspWorkerSettings, RadarInput, WaitStrategy};
pub use types::{WorkerError, WorkerOptions, WorkerSummary, WARMUP_FRAMES};

/// The iceoryx2 node name of the worker.
pub const NODE_NAME: &str = "dimrad-dsp-worker";

/// The configured network, or none for an empty `model`.
pub fn load_network(
    settings: &DspWorkerSettings,
) -> Result<Option<EnhancementNetwork>, WorkerError> {
    let path = &settings.model;
    if path.as_os_str().is_empty() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(|error| WorkerError::ReadModel {
        path: path.clone(),
        source: error,
    })?;
    Ok(Some(EnhancementNetwork::from_json(
        &text,
        &path.display().to_string(),
    )?))
}

/// Starts the chain from the state in `path` (`worker_state.bin`). One
/// taken with other settings is not used: the chain starts afresh, and the
/// log says so.
fn restore_state(pipeline: &mut FramePipeline, path: &std::path::Path) -> Result<(), WorkerError> {
    let saved = WorkerStateFile::read(path)?;
    match pipeline.restore_state(&saved.chain_state) {
        Ok(()) => tracing::info!(
            path = %path.display(),
            first_frame = saved.first_frame_index,
            "the chain continues from the recorded worker state"
        ),
        Err(error) => tracing::warn!(
            path = %path.display(),
            "{error}: the chain starts afresh, and the first frames may differ from the \
             recorded events"
        ),
    }
    Ok(())
}

/// Starts the worker and runs it until shutdown or `max_frames`.
pub fn run(
    settings: &DspWorkerSettings,
    chain: &PipelineConfig,
    options: &WorkerOptions,
) -> Result<WorkerSummary, WorkerError> {
    settings.validate()?;
    let radar = read_radar_cfg(&settings.radar_cfg)?;
    let network = load_network(settings)?;
    tracing::info!(
        model = %settings.model.display(),
        network = network.is_some(),
        input = ?settings.radar_input,
        "DSP worker starting"
    );
    let mount = Mount {
        height_cm: settings.mount_height_cm,
        tilt_rad: settings.mount_tilt_deg.to_radians(),
    };
    let mut pipeline = FramePipeline::new(&radar, chain, mount, network)?;
    if let Some(path) = &options.restore_state {
        restore_state(&mut pipeline, path)?;
    }
    let ipc = Ipc::open_exclusive(&options.ipc, NODE_NAME)?;
    match settings.radar_input {
        RadarInput::Cube => {
            worker::run::<RadarCubeFrame>(&ipc, &radar, pipeline, settings, options)
        }
        RadarInput::Points => {
            worker::run::<PointCloudFrame>(&ipc, &radar, pipeline, settings, options)
        }
    }
}
