//! Asking the DSP worker where its chain is: a consumer that records the
//! running system (`dimrad record`) publishes a [`WorkerStateRequest`];
//! before the next frame it dimensions, the worker answers with a
//! [`WorkerStateSnapshot`] of its chain's state, with every IMU sample up
//! to that frame's time taken. Replaying a recording from that state gives
//! the events the live system gave (docs/recording.md).
//!
//! The worker answers on its per-frame thread without allocating: the
//! snapshot is written into a loaned sample of fixed size.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::*;

use crate::code::code_enum;
use crate::payload::{impl_payload, FrameHeader};

/// Bytes a snapshot's chain state may take: room for the tracker's longest
/// window (2 × 2 × 10,000 values) and the IMU estimates a later frame can
/// use.
pub const MAX_WORKER_STATE_BYTES: usize = 256 * 1024;

/// A request for the worker's state at the next frame it dimensions.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.WorkerStateRequest")]
pub struct WorkerStateRequest {
    /// The common header (`frame_index`, `t_ns` unused).
    pub header: FrameHeader,
    /// Chosen by the requester; the snapshot carries it back.
    pub request_id: u64,
}

impl_payload!(WorkerStateRequest, version 1, topic "worker/state-request", buffer 4);

code_enum! {
    /// Whether a snapshot holds a state ([`WorkerStateSnapshot::status`]).
    pub enum SnapshotStatus {
        /// `state[..state_len]` is the chain's state.
        Saved = 0 => "saved",
        /// The state did not fit in [`MAX_WORKER_STATE_BYTES`].
        TooLarge = 1 => "too_large",
    }
}

/// The worker's chain state before it dimensioned one frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.WorkerStateSnapshot")]
pub struct WorkerStateSnapshot {
    /// `frame_index` and `t_ns`: the frame whose state this is (the
    /// recording's frame 0).
    pub header: FrameHeader,
    /// The request answered.
    pub request_id: u64,
    /// The worker's clock origin, sensor-clock ns: the frame's time on the
    /// chain's clock is `header.t_ns − clock_origin_ns`.
    pub clock_origin_ns: u64,
    /// The index (`FrameHeader::frame_index`) of the last IMU sample the
    /// chain took, if `imu_taken` is 1: a recording needs every later one.
    pub last_imu_index: u64,
    /// That sample's sensor-clock time, ns.
    pub last_imu_t_ns: u64,
    /// 1 when the chain has taken an IMU sample.
    pub imu_taken: u32,
    /// A [`SnapshotStatus`] code.
    pub status: u32,
    /// Bytes of `state` in use.
    pub state_len: u64,
    /// The chain state (`dimrad_pipeline::state`).
    pub state: [u8; MAX_WORKER_STATE_BYTES],
}

impl_payload!(WorkerStateSnapshot, version 1, topic "worker/state", buffer 2,
wire_len |snapshot| {
    core::mem::offset_of!(WorkerStateSnapshot, state)
        + (snapshot.state_len as usize).min(MAX_WORKER_STATE_BYTES)
});

impl WorkerStateSnapshot {
    /// The saved state, if the snapshot holds one.
    pub fn chain_state(&self) -> Option<&[u8]> {
        (SnapshotStatus::from_code(self.status) == Some(SnapshotStatus::Saved))
            .then(|| &self.state[..(self.state_len as usize).min(MAX_WORKER_STATE_BYTES)])
    }

    /// The last IMU sample the chain took: its index and sensor-clock time.
    pub fn last_imu(&self) -> Option<(u64, u64)> {
        (self.imu_taken == 1).then_some((self.last_imu_index, self.last_imu_t_ns))
    }
}
