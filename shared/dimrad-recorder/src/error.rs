//! Why recording the running system failed.

use dimrad_client::{ConnectError, EventReceiveError};
use dimrad_ipc::port::{PortError, PublishError, ReceiveFrameError};
use dimrad_recording::writer::RecordWriteError;
use dimrad_recording::RecordingError;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};
use thiserror::Error;

/// Why [`crate::Recorder`] failed.
#[derive(Debug, Error)]
pub enum RecordError {
    /// A service of the running system could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The stair events could not be subscribed to.
    #[error(transparent)]
    Connect(#[from] ConnectError),
    /// A frame, sample or snapshot could not be received.
    #[error(transparent)]
    Receive(#[from] ReceiveFrameError),
    /// A stair event could not be received.
    #[error(transparent)]
    ReceiveEvent(#[from] EventReceiveError),
    /// A request for the worker's state could not be sent.
    #[error("the request for the DSP worker's state could not be sent: {source}")]
    Request {
        /// The cause.
        #[source]
        source: PublishError,
    },
    /// The receiving thread's WaitSet could not be created.
    #[error("the recorder's WaitSet could not be created: {source}")]
    WaitSetCreate {
        /// iceoryx2's reason.
        #[source]
        source: WaitSetCreateError,
    },
    /// A subscriber could not be attached to the WaitSet.
    #[error("a subscriber could not be attached to the recorder's WaitSet: {source}")]
    WaitSetAttach {
        /// iceoryx2's reason.
        #[source]
        source: WaitSetAttachmentError,
    },
    /// Waiting on the WaitSet failed.
    #[error("waiting on the recorder's WaitSet failed: {source}")]
    Wait {
        /// iceoryx2's reason.
        #[source]
        source: WaitSetRunError,
    },
    /// The recording could not be written.
    #[error(transparent)]
    Write(#[from] RecordWriteError),
    /// `worker_state.bin` could not be written.
    #[error(transparent)]
    WorkerState(#[from] RecordingError),
    /// The writer thread could not be started.
    #[error("the recording's writer thread could not be started: {source}")]
    SpawnWriter {
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The writer thread panicked.
    #[error("the recording's writer thread panicked")]
    WriterPanicked,
    /// The worker's state is larger than a snapshot holds.
    #[error(
        "the DSP worker's state does not fit in a snapshot of {capacity_bytes} bytes (a \
         [dimensioning.tracking] window this long cannot be recorded)"
    )]
    StateTooLarge {
        /// `dimrad_ipc::worker_state::MAX_WORKER_STATE_BYTES`.
        capacity_bytes: usize,
    },
    /// A snapshot carries a status code this build does not know.
    #[error("the DSP worker sent a snapshot of unknown status {status}")]
    UnknownSnapshotStatus {
        /// The code.
        status: u32,
    },
    /// No usable state arrived in time.
    #[error(
        "the DSP worker sent no state the recording could start from within {timeout_s} s \
         ({requests} requests on {service}): is the worker running and processing frames?"
    )]
    NoState {
        /// How long the recorder waited, s.
        timeout_s: f64,
        /// Requests sent.
        requests: u64,
        /// The request service.
        service: String,
    },
}
