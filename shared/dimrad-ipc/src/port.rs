//! Publishers that write frames in place and subscribers that check the
//! layout version and wake on their transport's wake-up: what every
//! service uses, whatever the transport ([`crate::Transport`]) behind it.
//!
//! A port holds its transport behind the traits of the transport module:
//! shared memory (`shm`, loaned iceoryx2 samples) or, with the
//! `unix-socket` feature, the copying Unix-socket transport the zero-copy
//! design is measured against (docs/ipc.md). Callers see no difference but
//! the cost.

use core::cell::Cell;
use core::time::Duration;

use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;

pub use crate::error::{PortError, PublishError, ReceiveFrameError, SocketSetupError};
use crate::payload::{FrameHeader, Payload};
pub use crate::shm::{
    version_value, FRAME_PUBLISHED, ICEORYX2_ALLOCATIONS_PER_LOAN, LAYOUT_VERSION_KEY,
    PUBLISHER_DEAD,
};
use crate::trace::{monotonic_ns, LatencyTrace, Stage};
use crate::transport::{Held, ReceivePort, SendPort};
pub use crate::transport::{LOAN_FILL_BYTE, MAX_PUBLISHERS, MAX_SUBSCRIBERS};

/// The ports connected to a service now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Connections {
    /// Publishers.
    pub publishers: usize,
    /// Subscribers.
    pub subscribers: usize,
}

/// Publishes frames of `T`, written in place into the transport's loaned
/// frame (shared memory, or the copying transport's own buffer).
///
/// ```no_run
/// use dimrad_ipc::{Ipc, IpcSettings, payload::ImuSample, trace::Stage};
///
/// let ipc = Ipc::open(&IpcSettings::default(), "example")?;
/// let mut publisher = ipc.publisher::<ImuSample>(Stage::ReaderPublish)?;
/// publisher.publish(|sample| {
///     sample.header.t_ns = 1_000;
///     sample.accel_mps2 = [0.0, 0.0, 9.81];
/// })?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct FramePublisher<T: Payload> {
    port: Box<dyn SendPort<T>>,
    stage: Stage,
    sequence: u64,
}

impl<T: Payload> FramePublisher<T> {
    /// A publisher on `port` that stamps `stage`.
    pub(crate) fn new(port: Box<dyn SendPort<T>>, stage: Stage) -> Self {
        Self {
            port,
            stage,
            sequence: 0,
        }
    }

    /// Loans a frame, lets `fill` write it in place, then stamps the
    /// header (layout version, sequence, this publisher's stage), sends
    /// it and wakes the subscribers. Returns the frame's sequence number.
    ///
    /// Before `fill` runs, every byte of the frame is written with
    /// [`LOAN_FILL_BYTE`] (a pattern in debug builds, zero in release
    /// builds) and the header is reset: `fill` writes every field the frame
    /// uses and only the used part of its arrays, and a field it forgets
    /// shows up in debug-build tests. Nothing of the payload is built on
    /// the stack. Allocates nothing but iceoryx2's own
    /// [`ICEORYX2_ALLOCATIONS_PER_LOAN`] (nothing on the Unix-socket
    /// transport).
    pub fn publish(&mut self, fill: impl FnOnce(&mut T)) -> Result<u64, PublishError> {
        let sequence = self.sequence;
        let stage = self.stage;
        let mut fill = Some(fill);
        self.port.send_with(&mut |frame| {
            if let Some(fill) = fill.take() {
                write_frame(frame, sequence, stage, fill);
            }
        })?;
        self.sequence += 1;
        Ok(sequence)
    }

    /// Frames sent so far.
    pub fn frames_sent(&self) -> u64 {
        self.sequence
    }

    /// Heap allocations each [`FramePublisher::publish`] makes inside the
    /// transport: [`ICEORYX2_ALLOCATIONS_PER_LOAN`] on shared memory, none
    /// on the Unix-socket transport. The zero-allocation accounting of the
    /// services subtracts exactly this.
    pub fn allocations_per_publish(&self) -> u64 {
        self.port.allocations_per_send()
    }
}

/// Resets the header of `frame`, lets `fill` write the frame, then stamps
/// the layout version, `sequence` and `stage`.
fn write_frame<T: Payload>(frame: &mut T, sequence: u64, stage: Stage, fill: impl FnOnce(&mut T)) {
    *frame.header_mut() = FrameHeader {
        layout_version: T::LAYOUT_VERSION,
        source: 0,
        sequence,
        frame_index: 0,
        t_ns: 0,
        trace: LatencyTrace::EMPTY,
    };
    fill(frame);
    let header = frame.header_mut();
    header.layout_version = T::LAYOUT_VERSION;
    header.sequence = sequence;
    header.trace.stamp(stage, monotonic_ns());
}

/// A received frame; dereferences to the payload where its transport
/// keeps it (shared memory, or the subscriber's buffer).
#[derive(Debug)]
pub struct Received<T: Payload> {
    frame: Held<T>,
    received_ns: u64,
}

impl<T: Payload> Received<T> {
    /// CLOCK_MONOTONIC time at which this process took the frame.
    pub fn received_ns(&self) -> u64 {
        self.received_ns
    }
}

impl<T: Payload> core::ops::Deref for Received<T> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.frame
    }
}

/// What a subscriber's caller attaches to a WaitSet: the descriptor that
/// becomes readable when frames arrive (the listener's, or the socket's on
/// the Unix-socket transport). It does not own the descriptor.
#[derive(Debug)]
pub struct WakeSource(FileDescriptor);

impl FileDescriptorBased for WakeSource {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.0
    }
}

impl SynchronousMultiplexing for WakeSource {}

/// Receives frames of `T` and waits for them on its transport's wake-up.
#[derive(Debug)]
pub struct FrameSubscriber<T: Payload> {
    port: Box<dyn ReceivePort<T>>,
    wake: WakeSource,
    next_sequence: Cell<Option<u64>>,
    lost: Cell<u64>,
}

impl<T: Payload> FrameSubscriber<T> {
    /// A subscriber of `service` on `port`.
    pub(crate) fn new(port: Box<dyn ReceivePort<T>>, service: &str) -> Result<Self, PortError> {
        let fd = port.wake_fd();
        let wake = FileDescriptor::non_owning_new(fd)
            .map(WakeSource)
            .ok_or_else(|| PortError::WakeSource {
                service: service.to_owned(),
                fd,
            })?;
        Ok(Self {
            port,
            wake,
            next_sequence: Cell::new(None),
            lost: Cell::new(0),
        })
    }

    /// The next queued frame, if any. Allocation-free. Takes `&self`, so
    /// that the listener can stay attached to a WaitSet meanwhile.
    pub fn receive(&self) -> Result<Option<Received<T>>, ReceiveFrameError> {
        let Some(frame) = self.port.receive()? else {
            return Ok(None);
        };
        let received = Received {
            frame,
            received_ns: monotonic_ns(),
        };
        let header = received.header();
        if header.layout_version != T::LAYOUT_VERSION {
            return Err(ReceiveFrameError::LayoutVersion {
                expected: T::LAYOUT_VERSION,
                found: header.layout_version,
            });
        }
        if let Some(expected) = self.next_sequence.get() {
            // A restarted publisher counts from 0 again: not a loss.
            self.lost.set(
                self.lost
                    .get()
                    .saturating_add(header.sequence.saturating_sub(expected)),
            );
        }
        self.next_sequence
            .set(Some(header.sequence.wrapping_add(1)));
        Ok(Some(received))
    }

    /// Whether a frame is queued, without taking it: for a caller that
    /// polls (spins) instead of waiting. Allocation-free.
    pub fn has_frames(&self) -> Result<bool, ReceiveFrameError> {
        self.port.has_frames()
    }

    /// Waits up to `timeout` for a wake-up; true when at least one event
    /// arrived (then drain [`FrameSubscriber::receive`] until `None`; on
    /// the Unix-socket transport also at once when frames are queued). A
    /// signal (SIGTERM, SIGINT) ends the wait early with `false`, so that
    /// the caller can look at its shutdown flag.
    pub fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        self.port.wait(timeout)
    }

    /// Takes the pending wake-ups without waiting: call it after a
    /// caller's WaitSet woke on [`FrameSubscriber::wake_source`], so that the
    /// WaitSet does not wake again for the same events (on the Unix-socket
    /// transport: moves the frames off the socket into the subscriber's
    /// queue). Allocation-free.
    pub fn clear_wakeups(&self) -> Result<(), ReceiveFrameError> {
        self.port.clear_wakeups()
    }

    /// Frames this subscriber never saw (sequence gaps: its buffer overflowed).
    pub fn frames_lost(&self) -> u64 {
        self.lost.get()
    }

    /// Datagrams that were not a whole frame and were skipped (Unix-socket
    /// transport; always 0 on shared memory).
    pub fn datagrams_rejected(&self) -> u64 {
        self.port.datagrams_rejected()
    }

    /// What to attach to a caller's WaitSet.
    pub fn wake_source(&self) -> &WakeSource {
        &self.wake
    }
}
