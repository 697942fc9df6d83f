//! Publishers that write frames in place into shared memory, and
//! subscribers that check the layout version and wake on an event.
//!
//! Every publish-subscribe service `{prefix}/{topic}` is paired with an event
//! service `{prefix}/{topic}/event`: the publisher notifies
//! [`FRAME_PUBLISHED`] after each send, so a consumer can sleep in a listener
//! or a WaitSet (iceoryx2 WaitSets multiplex listeners, not subscribers).
//!
//! The same ports run over the copying transport (Unix domain datagram
//! sockets, docs/ipc.md) when the settings choose
//! [`Transport::UnixSocket`]; callers see no difference but the cost.

use core::cell::Cell;
use core::time::Duration;
use std::io;

use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::attribute::{AttributeKey, AttributeVerifier};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use thiserror::Error;

use crate::node::Transport;
use crate::payload::{FrameHeader, Payload};
use crate::socket::{PooledFrame, SocketPublisher, SocketSubscriber};
use crate::trace::{monotonic_ns, LatencyTrace, Stage};

/// Event id a publisher notifies after each frame it sends.
pub const FRAME_PUBLISHED: EventId = EventId::new(1);
/// Event id iceoryx2 notifies when a dead publisher's notifier is cleaned up.
pub const PUBLISHER_DEAD: EventId = EventId::new(2);

/// The service attribute that carries [`Payload::LAYOUT_VERSION`].
pub const LAYOUT_VERSION_KEY: &str = "dimrad.layout-version";

/// Heap allocations iceoryx2 0.10 makes inside `Publisher::loan_uninit`: it
/// wraps each loaned chunk's shared state in a fresh reference count
/// (`ChunkMutSharedState`, a few dozen bytes, freed at send). It is the only
/// allocation of the per-frame publish path; the zero-allocation tests count
/// it separately so that anything else shows up.
pub const ICEORYX2_ALLOCATIONS_PER_LOAN: u64 = 1;

/// Most publishers per service: one reader, plus a restarted reader whose
/// dead predecessor has not been cleaned up yet.
pub const MAX_PUBLISHERS: usize = 2;
/// Most subscribers per service: worker, deadline monitor, recorder, tools.
pub const MAX_SUBSCRIBERS: usize = 8;

/// Why a port could not be created.
#[derive(Debug, Clone, Error)]
pub enum PortError {
    /// The prefix and topic do not form a valid iceoryx2 service name.
    #[error("{service:?} is not a valid iceoryx2 service name")]
    BadServiceName {
        /// The rejected name.
        service: String,
    },
    /// The service exists with another layout version: the processes were
    /// built from different versions of dimrad-ipc.
    #[error(
        "service {service:?} carries payload layout version {found}, this program was built \
         for version {expected}: rebuild and restart every DimRad process together"
    )]
    LayoutVersionMismatch {
        /// The service.
        service: String,
        /// This program's [`Payload::LAYOUT_VERSION`].
        expected: u32,
        /// The service's version (`"none"` or the raw text if unreadable).
        found: String,
    },
    /// The service exists with another payload type or size.
    #[error(
        "service {service:?} exists with another payload type or size than this program's \
         {type_name}: a process built from another version (or another program) holds it; \
         stop it, or rebuild and restart every DimRad process together"
    )]
    IncompatibleTypes {
        /// The service.
        service: String,
        /// This program's payload type.
        type_name: &'static str,
    },
    /// The publish-subscribe service could not be opened or created.
    #[error("service {service:?} could not be opened or created: {error:?}")]
    PublishSubscribe {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        error: PublishSubscribeOpenOrCreateError,
    },
    /// The paired event service could not be opened or created.
    #[error("event service {service:?} could not be opened or created: {error:?}")]
    Event {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        error: EventOpenOrCreateError,
    },
    /// The publisher could not be created (e.g. too many publishers).
    #[error("publisher on {service:?} could not be created: {error:?}")]
    Publisher {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        error: PublisherCreateError,
    },
    /// The subscriber could not be created (e.g. too many subscribers).
    #[error("subscriber on {service:?} could not be created: {error:?}")]
    Subscriber {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        error: SubscriberCreateError,
    },
    /// The notifier could not be created.
    #[error("notifier on {service:?} could not be created: {error:?}")]
    Notifier {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        error: NotifierCreateError,
    },
    /// The listener could not be created.
    #[error("listener on {service:?} could not be created: {error:?}")]
    Listener {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        error: ListenerCreateError,
    },
    /// The subscriber's wake-up descriptor is not open (iceoryx2's
    /// listener or the socket gave none).
    #[error("subscriber on {service:?}: its wake-up descriptor {fd} is not open")]
    WakeSource {
        /// The service.
        service: String,
        /// The descriptor number.
        fd: i32,
    },
    /// A port of the Unix-socket transport could not be set up.
    #[error("Unix-socket port on {service:?}: {reason}")]
    Socket {
        /// The service.
        service: String,
        /// What failed.
        reason: String,
    },
}

/// Why [`FramePublisher::publish`] failed; no subscriber got the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PublishError {
    /// No sample could be loaned (all are held by slow subscribers).
    #[error("no shared-memory sample could be loaned: {0:?}")]
    Loan(LoanError),
    /// The sample could not be delivered.
    #[error("the sample could not be sent: {0:?}")]
    Send(SendError),
    /// The frame was sent but the wake-up event could not be signalled.
    #[error("the frame was sent but its wake-up event failed: {0:?}")]
    Notify(NotifierNotifyError),
    /// Every subscriber's socket refused the frame, at least one for
    /// another reason than a full queue (Unix-socket transport; the errno).
    #[error("no subscriber's socket took the frame: {}", io::Error::from_raw_os_error(*.0))]
    Socket(i32),
}

/// Why [`FrameSubscriber::receive`] or [`FrameSubscriber::wait`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ReceiveFrameError {
    /// iceoryx2 could not receive, or (both transports) the caller holds
    /// as many frames as it may (`ExceedsMaxBorrows`).
    #[error("receiving failed: {0:?}")]
    Receive(ReceiveError),
    /// A frame carries another layout version than this program's.
    #[error("a frame carries payload layout version {found}, expected {expected}")]
    LayoutVersion {
        /// This program's version.
        expected: u32,
        /// The frame's version.
        found: u32,
    },
    /// Waiting on the listener failed.
    #[error("waiting for frames failed: {0:?}")]
    Wait(ListenerWaitError),
    /// Reading or polling the socket failed (Unix-socket transport; the errno).
    #[error("receiving from the socket failed: {}", io::Error::from_raw_os_error(*.0))]
    Socket(i32),
}

fn layout_verifier<T: Payload>(service: &str) -> Result<AttributeVerifier, PortError> {
    let bad = || PortError::BadServiceName {
        service: service.to_owned(),
    };
    let key = AttributeKey::new(LAYOUT_VERSION_KEY.as_bytes()).map_err(|_| bad())?;
    let value = version_value(T::LAYOUT_VERSION);
    let value =
        iceoryx2::service::attribute::AttributeValue::new(value.as_bytes()).map_err(|_| bad())?;
    AttributeVerifier::new()
        .require(&key, &value)
        .map_err(|_| bad())
}

/// The attribute text of a layout version.
pub fn version_value(version: u32) -> String {
    version.to_string()
}

type PubSubFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Opens or creates `service` for `T` and its event service, with the
/// QoS every DimRad process uses, checking the layout version.
fn open_services<T: Payload>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<(PubSubFactory<T>, EventFactory), PortError> {
    let bad = || PortError::BadServiceName {
        service: service.to_owned(),
    };
    let name = ServiceName::new(service).map_err(|_| bad())?;
    let event_service = format!("{service}/event");
    let event_name = ServiceName::new(&event_service).map_err(|_| bad())?;
    let pubsub = pubsub_builder::<T>(node, &name)
        .open_or_create_with_attributes(&layout_verifier::<T>(service)?)
        .map_err(|error| classify_open_error::<T>(node, &name, service, error))?;
    let event = node
        .service_builder(&event_name)
        .event()
        .max_notifiers(MAX_PUBLISHERS)
        .max_listeners(MAX_SUBSCRIBERS)
        .notifier_dead_event(PUBLISHER_DEAD)
        .open_or_create()
        .map_err(|error| PortError::Event {
            service: event_service,
            error,
        })?;
    Ok((pubsub, event))
}

fn pubsub_builder<T: Payload>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), ipc::Service> {
    node.service_builder(name)
        .publish_subscribe::<T>()
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(T::SUBSCRIBER_BUFFER)
        .history_size(0)
        .enable_safe_overflow(true)
}

/// Turns iceoryx2's open failure into the DimRad error that says what to do.
fn classify_open_error<T: Payload>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    service: &str,
    error: PublishSubscribeOpenOrCreateError,
) -> PortError {
    use PublishSubscribeOpenError as Open;
    match error {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            Open::IncompatibleAttributes,
        ) => {
            let found = pubsub_builder::<T>(node, name)
                .open()
                .ok()
                .and_then(|existing| {
                    let key = AttributeKey::new(LAYOUT_VERSION_KEY.as_bytes()).ok()?;
                    existing
                        .attributes()
                        .key_value(&key, 0)
                        .map(|value| value.to_string())
                })
                .unwrap_or_else(|| "none".to_owned());
            PortError::LayoutVersionMismatch {
                service: service.to_owned(),
                expected: T::LAYOUT_VERSION,
                found,
            }
        }
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(Open::IncompatibleTypes) => {
            PortError::IncompatibleTypes {
                service: service.to_owned(),
                // SAFETY: only reads the name the derive macro generated.
                type_name: unsafe { <T as ZeroCopySend>::type_name() },
            }
        }
        error => PortError::PublishSubscribe {
            service: service.to_owned(),
            error,
        },
    }
}

/// The ports connected to a service now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Connections {
    /// Publishers.
    pub publishers: usize,
    /// Subscribers.
    pub subscribers: usize,
}

/// The ports of `service` now, on `transport`.
pub(crate) fn connections<T: Payload>(
    node: &Node<ipc::Service>,
    transport: Transport,
    service: &str,
) -> Result<Connections, PortError> {
    if transport == Transport::UnixSocket {
        let (publishers, subscribers) = crate::socket::connected_ports(service)?;
        return Ok(Connections {
            publishers,
            subscribers,
        });
    }
    let (pubsub, _event) = open_services::<T>(node, service)?;
    let dynamic = pubsub.dynamic_config();
    Ok(Connections {
        publishers: dynamic.number_of_publishers(),
        subscribers: dynamic.number_of_subscribers(),
    })
}

/// Publishes frames of `T`, written in place into loaned shared memory
/// (or, on the Unix-socket transport, into the publisher's own buffer and
/// sent as a datagram to each subscriber).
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
    port: PublisherPort<T>,
    stage: Stage,
    sequence: u64,
}

/// The transport side of a [`FramePublisher`].
#[derive(Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "one per port, made at start-up; a box would add an indirection to every frame"
)]
enum PublisherPort<T: Payload> {
    SharedMemory {
        publisher: Publisher<ipc::Service, T, ()>,
        notifier: Notifier<ipc::Service>,
        _services: (PubSubFactory<T>, EventFactory),
    },
    UnixSocket(SocketPublisher<T>),
}

impl<T: Payload> FramePublisher<T> {
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        transport: Transport,
        service: &str,
        stage: Stage,
    ) -> Result<Self, PortError> {
        let port = match transport {
            Transport::SharedMemory => {
                let (pubsub, event) = open_services::<T>(node, service)?;
                let publisher =
                    pubsub
                        .publisher_builder()
                        .create()
                        .map_err(|error| PortError::Publisher {
                            service: service.to_owned(),
                            error,
                        })?;
                let notifier =
                    event
                        .notifier_builder()
                        .create()
                        .map_err(|error| PortError::Notifier {
                            service: format!("{service}/event"),
                            error,
                        })?;
                PublisherPort::SharedMemory {
                    publisher,
                    notifier,
                    _services: (pubsub, event),
                }
            }
            Transport::UnixSocket => PublisherPort::UnixSocket(SocketPublisher::create(service)?),
        };
        Ok(Self {
            port,
            stage,
            sequence: 0,
        })
    }

    /// Loans a sample, lets `fill` write the frame directly into shared
    /// memory, then stamps the header (layout version, sequence, this
    /// publisher's stage), sends the sample and wakes the subscribers.
    /// Returns the frame's sequence number.
    ///
    /// The header is reset before `fill` runs; everything else holds the
    /// bytes of an earlier frame (or zeros), so `fill` writes every field the
    /// frame uses and only the used part of its arrays — nothing of the
    /// payload is built on the stack. Allocates nothing but iceoryx2's own
    /// [`ICEORYX2_ALLOCATIONS_PER_LOAN`] (nothing on the Unix-socket
    /// transport).
    pub fn publish(&mut self, fill: impl FnOnce(&mut T)) -> Result<u64, PublishError> {
        let sequence = self.sequence;
        let stage = self.stage;
        match &mut self.port {
            PublisherPort::SharedMemory {
                publisher,
                notifier,
                ..
            } => {
                let sample = publisher.loan_uninit().map_err(PublishError::Loan)?;
                // SAFETY: `T: Payload` promises a repr(C) type whose every bit
                // pattern is valid, and the loaned memory is an mmap'ed
                // shared-memory segment: the kernel zero-fills it when it is
                // created and every later byte was written by an earlier
                // frame, so all its bytes are initialised.
                let mut sample = unsafe { sample.assume_init() };
                write_frame(sample.payload_mut(), sequence, stage, fill);
                sample.send().map_err(PublishError::Send)?;
                self.sequence += 1;
                notifier
                    .notify_with_custom_event_id(FRAME_PUBLISHED)
                    .map_err(PublishError::Notify)?;
            }
            PublisherPort::UnixSocket(port) => {
                write_frame(port.frame_mut(), sequence, stage, fill);
                port.send()?;
                self.sequence += 1;
            }
        }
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
        match self.port {
            PublisherPort::SharedMemory { .. } => ICEORYX2_ALLOCATIONS_PER_LOAN,
            PublisherPort::UnixSocket(_) => 0,
        }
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

/// A received frame; dereferences to the payload in shared memory (or in
/// the subscriber's buffer, on the Unix-socket transport).
#[derive(Debug)]
pub struct Received<T: Payload> {
    frame: ReceivedFrame<T>,
    received_ns: u64,
}

/// Where a [`Received`] frame lives.
#[derive(Debug)]
enum ReceivedFrame<T: Payload> {
    SharedMemory(Sample<ipc::Service, T, ()>),
    UnixSocket(PooledFrame<T>),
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
        match &self.frame {
            ReceivedFrame::SharedMemory(sample) => sample.payload(),
            ReceivedFrame::UnixSocket(frame) => frame,
        }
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

/// Receives frames of `T` and waits for them: on the paired event service
/// (shared memory) or on the socket (Unix-socket transport).
#[derive(Debug)]
pub struct FrameSubscriber<T: Payload> {
    port: SubscriberPort<T>,
    wake: WakeSource,
    next_sequence: Cell<Option<u64>>,
    lost: Cell<u64>,
}

/// The transport side of a [`FrameSubscriber`].
#[derive(Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "one per port, made at start-up; a box would add an indirection to every frame"
)]
enum SubscriberPort<T: Payload> {
    SharedMemory {
        subscriber: Subscriber<ipc::Service, T, ()>,
        listener: Listener<ipc::Service>,
        _services: (PubSubFactory<T>, EventFactory),
    },
    UnixSocket(SocketSubscriber<T>),
}

impl<T: Payload> FrameSubscriber<T> {
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        transport: Transport,
        service: &str,
    ) -> Result<Self, PortError> {
        let (port, fd) = match transport {
            Transport::SharedMemory => {
                let (pubsub, event) = open_services::<T>(node, service)?;
                let subscriber = pubsub.subscriber_builder().create().map_err(|error| {
                    PortError::Subscriber {
                        service: service.to_owned(),
                        error,
                    }
                })?;
                let listener =
                    event
                        .listener_builder()
                        .create()
                        .map_err(|error| PortError::Listener {
                            service: format!("{service}/event"),
                            error,
                        })?;
                // SAFETY: only reads the number; the listener keeps the
                // descriptor open as long as this subscriber lives.
                let fd = unsafe { listener.file_descriptor().native_handle() };
                let port = SubscriberPort::SharedMemory {
                    subscriber,
                    listener,
                    _services: (pubsub, event),
                };
                (port, fd)
            }
            Transport::UnixSocket => {
                let socket = SocketSubscriber::create(service)?;
                let fd = socket.raw_fd();
                (SubscriberPort::UnixSocket(socket), fd)
            }
        };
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
        let frame = match &self.port {
            SubscriberPort::SharedMemory { subscriber, .. } => subscriber
                .receive()
                .map_err(ReceiveFrameError::Receive)?
                .map(ReceivedFrame::SharedMemory),
            SubscriberPort::UnixSocket(socket) => socket.take()?.map(ReceivedFrame::UnixSocket),
        };
        let Some(frame) = frame else {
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
        match &self.port {
            SubscriberPort::SharedMemory { subscriber, .. } => {
                subscriber.has_samples().map_err(|error| {
                    ReceiveFrameError::Receive(ReceiveError::ConnectionFailure(error))
                })
            }
            SubscriberPort::UnixSocket(socket) => socket.has_frames(),
        }
    }

    /// Waits up to `timeout` for a wake-up; true when at least one event
    /// arrived (then drain [`FrameSubscriber::receive`] until `None`; on
    /// the Unix-socket transport also at once when frames are queued). A
    /// signal (SIGTERM, SIGINT) ends the wait early with `false`, so that
    /// the caller can look at its shutdown flag.
    pub fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        match &self.port {
            SubscriberPort::SharedMemory { listener, .. } => {
                match listener.timed_wait(|_| {}, timeout) {
                    Ok(events) => Ok(events > 0),
                    Err(ListenerWaitError::InterruptSignal) => Ok(false),
                    Err(error) => Err(ReceiveFrameError::Wait(error)),
                }
            }
            SubscriberPort::UnixSocket(socket) => socket.wait(timeout),
        }
    }

    /// Takes the pending wake-ups without waiting: call it after a
    /// caller's WaitSet woke on [`FrameSubscriber::wake_source`], so that the
    /// WaitSet does not wake again for the same events (on the Unix-socket
    /// transport: moves the frames off the socket into the subscriber's
    /// queue). Allocation-free.
    pub fn clear_wakeups(&self) -> Result<(), ReceiveFrameError> {
        match &self.port {
            SubscriberPort::SharedMemory { listener, .. } => listener
                .try_wait(|_| {})
                .map(|_| ())
                .map_err(ReceiveFrameError::Wait),
            SubscriberPort::UnixSocket(socket) => socket.drain(),
        }
    }

    /// Frames this subscriber never saw (sequence gaps: its buffer overflowed).
    pub fn frames_lost(&self) -> u64 {
        self.lost.get()
    }

    /// Datagrams that were not a whole frame and were skipped (Unix-socket
    /// transport; always 0 on shared memory).
    pub fn datagrams_rejected(&self) -> u64 {
        match &self.port {
            SubscriberPort::SharedMemory { .. } => 0,
            SubscriberPort::UnixSocket(socket) => socket.datagrams_rejected(),
        }
    }

    /// What to attach to a caller's WaitSet.
    pub fn wake_source(&self) -> &WakeSource {
        &self.wake
    }
}
