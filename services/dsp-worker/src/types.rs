//! What the worker's start-up and its loop share: the run's options, the
//! counters it reports and the errors it stops with.

use std::path::PathBuf;

use dimrad_core::radar_config::RawLayoutError;
use dimrad_core::settings::InvalidSetting;
use dimrad_dimensioning::network::ModelLoadError;
use dimrad_ipc::port::{PortError, ReceiveFrameError};
use dimrad_ipc::{IpcOpenError, IpcSettings};
use dimrad_pipeline::PipelineBuildError;
use dimrad_recording::RecordingError;
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::radar_cfg::RadarCfgError;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};
use serde::Serialize;
use thiserror::Error;

/// Frames processed before the steady state begins (first loans, caches).
pub const WARMUP_FRAMES: u64 = 2;

/// Why the worker could not start or stopped with an error.
#[derive(Debug, Error)]
pub enum WorkerError {
    /// A setting is out of range.
    #[error("dsp_worker.{0}")]
    Setting(#[from] InvalidSetting),
    /// The radar configuration could not be read or is invalid.
    #[error("[dsp_worker] radar_cfg: {0}")]
    RadarCfg(#[from] RadarCfgError),
    /// The radar configuration has no raw frame layout (cube input).
    #[error("[dsp_worker] radar_cfg = {}: {source}", path.display())]
    RawLayout {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: RawLayoutError,
    },
    /// The configured model file could not be read.
    #[error(
        "[dsp_worker] model = {}: {source} (set model = \"\" to run without the network)",
        path.display()
    )]
    ReadModel {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The model file is malformed.
    #[error(transparent)]
    Model(#[from] ModelLoadError),
    /// The chain rejected its configuration.
    #[error(transparent)]
    Pipeline(#[from] PipelineBuildError),
    /// The worker state to start from could not be read.
    #[error(transparent)]
    WorkerState(#[from] RecordingError),
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Ipc(#[from] IpcOpenError),
    /// A service could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// Receiving failed (e.g. a frame of another layout version).
    #[error(transparent)]
    Receive(#[from] ReceiveFrameError),
    /// The WaitSet could not be created.
    #[error("the WaitSet could not be created: {0}")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A listener could not be attached to the WaitSet.
    #[error("a listener could not be attached to the WaitSet: {0}")]
    WaitSetAttach(#[source] WaitSetAttachmentError),
    /// Waiting failed.
    #[error("waiting on the WaitSet failed: {0}")]
    WaitSetRun(#[source] WaitSetRunError),
}

/// Counters of one run, printed as one JSON line when the worker stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct WorkerSummary {
    /// Radar frames run through the chain (or flagged incomplete).
    pub frames_processed: u64,
    /// Stair events published.
    pub events_published: u64,
    /// Events or target lists that could not be published.
    pub publish_errors: u64,
    /// Radar frames lost before the worker took them (sequence gaps).
    pub radar_frames_lost: u64,
    /// IMU samples received.
    pub imu_samples: u64,
    /// IMU samples lost before the worker took them.
    pub imu_samples_lost: u64,
    /// Datagrams on the radar and IMU sockets that were not a whole frame
    /// of this build and were skipped (Unix-socket transport; 0 on shared
    /// memory).
    pub datagrams_rejected: u64,
    /// IMU samples handed to the chain before their frame (queue full).
    pub imu_fed_early: u64,
    /// Frames processed without an IMU sample of their time or later
    /// (IMU silent or the hold limit reached).
    pub frames_not_waited_for_imu: u64,
    /// Events flagged as sensor fault.
    pub sensor_faults: u64,
    /// Chain-state snapshots published on request (`dimrad record`).
    pub state_snapshots: u64,
    /// Of those, snapshots whose state did not fit (logged rate-limited:
    /// the first, then one per 10 s).
    pub state_snapshots_too_large: u64,
    /// Radar frames whose dimensions were not the worker's radar
    /// configuration's (sensor faults; logged rate-limited: the first,
    /// then one per 10 s).
    pub radar_layout_mismatches: u64,
    /// Silences of the radar longer than the deadline (1.5 frame periods).
    pub radar_deadline_misses: u64,
    /// Messages of the per-frame thread held back by its rate limit (one
    /// message of a kind per 10 s; each logged one says how many of its
    /// kind were held back before it).
    pub log_messages_held_back: u64,
    /// Heap allocations of the per-frame path after [`WARMUP_FRAMES`],
    /// iceoryx2's loan allocations excluded.
    pub steady_state_allocations: u64,
    /// iceoryx2 0.10's per-loan allocations in the same span.
    pub iceoryx2_loan_allocations: u64,
    /// Allocations inside iceoryx2's WaitSet wake-ups in the same span (it
    /// collects the triggered attachments in a fresh vector each time).
    pub iceoryx2_waitset_allocations: u64,
}

/// Everything [`run`] needs besides the settings.
#[derive(Debug)]
pub struct WorkerOptions {
    /// iceoryx2 configuration and service prefix.
    pub ipc: IpcSettings,
    /// Raised by SIGINT/SIGTERM.
    pub shutdown: Shutdown,
    /// Sensor-clock time (ns) that is t = 0 of the chain: the clock origin
    /// the supervisor gives the replaying readers (0 for live sensors).
    pub clock_origin_ns: u64,
    /// Stop after this many frames (0: until shut down).
    pub max_frames: u64,
    /// A recording's `worker_state.bin` to start the chain from (a replay
    /// of a recording begun in the middle of a run).
    pub restore_state: Option<PathBuf>,
}
