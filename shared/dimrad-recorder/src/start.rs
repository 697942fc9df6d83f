//! Where a recording starts: the DSP worker's state at the recording's
//! first frame (`worker_state.bin`), so that a recording begun at any
//! moment of a run replays to the events the live system gave.
//!
//! The receiving thread asks the worker for its state
//! ([`StateRequester`]) and accepts the answer only when the recording can
//! hold everything after it: the snapshot's frame and every IMU sample
//! after the last one the worker's chain took. Otherwise it asks again (the
//! worker answers before its next frame). The writer thread then writes
//! from that frame on ([`RecordingStart`]).

use std::time::{Duration, Instant};

use dimrad_ipc::port::FramePublisher;
use dimrad_ipc::trace::Stage;
use dimrad_ipc::worker_state::{
    SnapshotStatus, WorkerStateRequest, WorkerStateSnapshot, MAX_WORKER_STATE_BYTES,
};
use dimrad_ipc::Ipc;
use dimrad_recording::worker_state::WorkerStateFile;

use crate::error::RecordError;

/// Where the recording starts, as the writer thread needs it.
#[derive(Debug)]
pub(crate) struct RecordingStart {
    /// The live index of the recording's frame 0.
    pub first_frame_index: u64,
    /// Frame 0's sensor-clock time, ns: the recording's t = 0.
    pub first_frame_t_ns: u64,
    /// The index of the last IMU sample the worker's chain had taken.
    last_imu_index: Option<u64>,
    /// What `worker_state.bin` holds.
    pub file: WorkerStateFile,
}

impl RecordingStart {
    /// Whether the radar frame `index` belongs to the recording.
    pub fn keeps_frame(&self, index: u64) -> bool {
        index >= self.first_frame_index
    }

    /// Whether the IMU sample `index` taken at `t_ns` belongs to the
    /// recording: the chain had not taken it, and it lies at or after
    /// frame 0.
    pub fn keeps_imu(&self, index: u64, t_ns: u64) -> bool {
        self.last_imu_index.is_none_or(|last| index > last) && t_ns >= self.first_frame_t_ns
    }
}

/// Asks the worker for its state until it sends one the recording can
/// start from. Allocation-free after [`StateRequester::new`].
#[derive(Debug)]
pub(crate) struct StateRequester {
    requests: FramePublisher<WorkerStateRequest>,
    /// This process's requests: its id in the high half, a count below.
    request_id: u64,
    first_frame_received: Option<u64>,
    first_imu_received: Option<u64>,
    /// Reserved for the accepted state.
    buffer: Option<Vec<u8>>,
    /// When the first request went out.
    first_asked: Option<Instant>,
    /// Requests sent.
    pub requests_sent: u64,
}

impl StateRequester {
    /// Opens the request service of `ipc` and reserves the state's buffer.
    pub fn new(ipc: &Ipc) -> Result<Self, RecordError> {
        Ok(Self {
            requests: ipc.publisher::<WorkerStateRequest>(Stage::EventPublish)?,
            request_id: u64::from(std::process::id()) << 32,
            first_frame_received: None,
            first_imu_received: None,
            buffer: Some(Vec::with_capacity(MAX_WORKER_STATE_BYTES)),
            first_asked: None,
            requests_sent: 0,
        })
    }

    /// Asks (again) for the worker's state at its next frame.
    pub fn request(&mut self) -> Result<(), RecordError> {
        self.request_id += 1;
        let request_id = self.request_id;
        self.requests
            .publish(|out| out.request_id = request_id)
            .map_err(|source| RecordError::Request { source })?;
        self.requests_sent += 1;
        self.first_asked.get_or_insert_with(Instant::now);
        Ok(())
    }

    /// Whether the state is still awaited after `timeout` since the first
    /// request.
    pub fn timed_out(&self, timeout: Duration) -> bool {
        self.buffer.is_some() && self.first_asked.is_some_and(|at| at.elapsed() >= timeout)
    }

    /// Notes a radar frame the recorder received.
    pub fn frame_received(&mut self, index: u64) {
        self.first_frame_received.get_or_insert(index);
    }

    /// Notes an IMU sample the recorder received.
    pub fn imu_received(&mut self, index: u64) {
        self.first_imu_received.get_or_insert(index);
    }

    /// The start of the recording, if `snapshot` answers the latest request
    /// and the recording holds everything after it; asks again if it does
    /// not. An error for a state too large to send.
    pub fn consider(
        &mut self,
        snapshot: &WorkerStateSnapshot,
    ) -> Result<Option<RecordingStart>, RecordError> {
        if self.buffer.is_none() || snapshot.request_id != self.request_id {
            return Ok(None);
        }
        let Some(chain_state) = snapshot.chain_state() else {
            return Err(match SnapshotStatus::from_code(snapshot.status) {
                Some(SnapshotStatus::TooLarge) => RecordError::StateTooLarge {
                    capacity_bytes: MAX_WORKER_STATE_BYTES,
                },
                _ => RecordError::UnknownSnapshotStatus {
                    status: snapshot.status,
                },
            });
        };
        let frame = snapshot.header.frame_index;
        let has_frame = self
            .first_frame_received
            .is_some_and(|first| first <= frame);
        let last_imu = snapshot.last_imu();
        let has_imu = match (last_imu, self.first_imu_received) {
            (Some((last, _)), Some(first)) => first <= last + 1,
            (None, Some(first)) => first == 0,
            (None, None) => true,
            (Some(_), None) => false,
        };
        if !(has_frame && has_imu) {
            self.request()?;
            return Ok(None);
        }
        let Some(mut buffer) = self.buffer.take() else {
            return Ok(None);
        };
        buffer.extend_from_slice(chain_state);
        Ok(Some(RecordingStart {
            first_frame_index: frame,
            first_frame_t_ns: snapshot.header.t_ns,
            last_imu_index: last_imu.map(|(index, _)| index),
            file: WorkerStateFile {
                first_frame_index: frame,
                first_frame_offset_ns: snapshot
                    .header
                    .t_ns
                    .saturating_sub(snapshot.clock_origin_ns),
                chain_state: buffer,
            },
        }))
    }
}
