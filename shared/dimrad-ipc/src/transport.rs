//! What a transport does for the ports of [`crate::port`]: the two traits
//! every transport implements, the frame a subscriber hands out while its
//! caller holds it, and what all transports share (their limits, and how
//! a loaned frame is written in full before the publisher's code sees it).
//!
//! Shared memory ([`crate::shm`]) is always built; the copying Unix-socket
//! transport (`socket`) only with the `unix-socket` feature.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::error::{PublishError, ReceiveFrameError};
use crate::payload::Payload;
#[cfg(feature = "unix-socket")]
use crate::pool::PooledFrame;

/// Most publishers per service: one reader, plus a restarted reader whose
/// dead predecessor has not been cleaned up yet.
pub const MAX_PUBLISHERS: usize = 2;
/// Most subscribers per service: worker, deadline monitor, recorder, tools.
pub const MAX_SUBSCRIBERS: usize = 8;

/// The byte every loaned frame is filled with before the publisher writes
/// it: zero in release builds; in debug builds a pattern no publisher
/// writes on purpose, so that a field it leaves unwritten shows up in
/// tests as a wild value instead of an older frame's or a plausible zero.
pub const LOAN_FILL_BYTE: u8 = if cfg!(debug_assertions) { 0xA5 } else { 0 };

/// Fills every byte of `frame` with [`LOAN_FILL_BYTE`]. `T: Payload` is
/// `Pod`: any byte pattern is a valid value.
#[cfg(feature = "unix-socket")]
pub(crate) fn fill_loan<T: Payload>(frame: &mut T) {
    bytemuck::bytes_of_mut(frame).fill(LOAN_FILL_BYTE);
}

/// The sending side of a transport.
pub(crate) trait SendPort<T: Payload>: Debug {
    /// Lends the next frame, every byte written ([`fill_loan`]), lets
    /// `write` fill it, sends it and wakes the subscribers.
    /// Allocation-free but for [`SendPort::allocations_per_send`].
    fn send_with(&mut self, write: &mut dyn FnMut(&mut T)) -> Result<(), PublishError>;

    /// Heap allocations each [`SendPort::send_with`] makes inside the
    /// transport's own code.
    fn allocations_per_send(&self) -> u64;
}

/// The receiving side of a transport. Every method is allocation-free.
pub(crate) trait ReceivePort<T: Payload>: Debug {
    /// The next queued frame, if any.
    fn receive(&self) -> Result<Option<Held<T>>, ReceiveFrameError>;
    /// Whether a frame is queued, without taking it.
    fn has_frames(&self) -> Result<bool, ReceiveFrameError>;
    /// Waits up to `timeout` for a wake-up; false on timeout or a signal.
    fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError>;
    /// Takes the pending wake-ups without waiting.
    fn clear_wakeups(&self) -> Result<(), ReceiveFrameError>;
    /// The descriptor that becomes readable when frames arrive.
    fn wake_fd(&self) -> i32;
    /// Datagrams that were not a whole frame of this build and were
    /// skipped (0 for a transport without datagrams).
    fn datagrams_rejected(&self) -> u64 {
        0
    }
}

/// A received frame, where its transport keeps it until it is dropped.
#[derive(Debug)]
pub(crate) enum Held<T: Payload> {
    /// A sample in shared memory.
    SharedMemory(Sample<ipc::Service, T, ()>),
    /// A copy in one of the subscriber's buffers.
    #[cfg(feature = "unix-socket")]
    Pooled(PooledFrame<T>),
}

impl<T: Payload> core::ops::Deref for Held<T> {
    type Target = T;

    fn deref(&self) -> &T {
        match self {
            Self::SharedMemory(sample) => sample.payload(),
            #[cfg(feature = "unix-socket")]
            Self::Pooled(frame) => frame,
        }
    }
}
