//! Publishers that write frames in place into shared memory, and
//! subscribers that check the layout version and wake on an event.
//!
//! Every publish-subscribe service `{prefix}/{topic}` is paired with an event
//! service `{prefix}/{topic}/event`: the publisher notifies
//! [`FRAME_PUBLISHED`] after each send, so a consumer can sleep in a listener
//! or a WaitSet (iceoryx2 WaitSets multiplex listeners, not subscribers).

use core::cell::Cell;
use core::marker::PhantomData;
use core::time::Duration;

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
use thiserror::Error;

use crate::payload::{FrameHeader, Payload};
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
}

/// Why [`FramePublisher::publish`] failed; the frame was not sent.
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
}

/// Why [`FrameSubscriber::receive`] or [`FrameSubscriber::wait`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ReceiveFrameError {
    /// iceoryx2 could not receive.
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

/// The ports of `service` now.
pub(crate) fn connections<T: Payload>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<Connections, PortError> {
    let (pubsub, _event) = open_services::<T>(node, service)?;
    let dynamic = pubsub.dynamic_config();
    Ok(Connections {
        publishers: dynamic.number_of_publishers(),
        subscribers: dynamic.number_of_subscribers(),
    })
}

/// Publishes frames of `T`, written in place into loaned shared memory.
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
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    _services: (PubSubFactory<T>, EventFactory),
    stage: Stage,
    sequence: u64,
}

impl<T: Payload> FramePublisher<T> {
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        service: &str,
        stage: Stage,
    ) -> Result<Self, PortError> {
        let (pubsub, event) = open_services::<T>(node, service)?;
        let publisher =
            pubsub
                .publisher_builder()
                .create()
                .map_err(|error| PortError::Publisher {
                    service: service.to_owned(),
                    error,
                })?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|error| PortError::Notifier {
                service: format!("{service}/event"),
                error,
            })?;
        Ok(Self {
            publisher,
            notifier,
            _services: (pubsub, event),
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
    /// [`ICEORYX2_ALLOCATIONS_PER_LOAN`].
    pub fn publish(&mut self, fill: impl FnOnce(&mut T)) -> Result<u64, PublishError> {
        let sample = self.publisher.loan_uninit().map_err(PublishError::Loan)?;
        // SAFETY: `T: Payload` promises a repr(C) type whose every bit pattern
        // is valid, and the loaned memory is an mmap'ed shared-memory segment:
        // the kernel zero-fills it when it is created and every later byte was
        // written by an earlier frame, so all its bytes are initialised.
        let mut sample = unsafe { sample.assume_init() };
        let payload = sample.payload_mut();
        *payload.header_mut() = FrameHeader {
            layout_version: T::LAYOUT_VERSION,
            source: 0,
            sequence: self.sequence,
            frame_index: 0,
            t_ns: 0,
            trace: LatencyTrace::EMPTY,
        };
        fill(payload);
        let header = payload.header_mut();
        header.layout_version = T::LAYOUT_VERSION;
        header.sequence = self.sequence;
        header.trace.stamp(self.stage, monotonic_ns());
        sample.send().map_err(PublishError::Send)?;
        let sequence = self.sequence;
        self.sequence += 1;
        self.notifier
            .notify_with_custom_event_id(FRAME_PUBLISHED)
            .map_err(PublishError::Notify)?;
        Ok(sequence)
    }

    /// Frames sent so far.
    pub fn frames_sent(&self) -> u64 {
        self.sequence
    }
}

/// A received frame; dereferences to the payload in shared memory.
#[derive(Debug)]
pub struct Received<T: Payload> {
    sample: Sample<ipc::Service, T, ()>,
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
        self.sample.payload()
    }
}

/// Receives frames of `T` and waits for them on the paired event service.
#[derive(Debug)]
pub struct FrameSubscriber<T: Payload> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    _services: (PubSubFactory<T>, EventFactory),
    next_sequence: Cell<Option<u64>>,
    lost: Cell<u64>,
    _payload: PhantomData<T>,
}

impl<T: Payload> FrameSubscriber<T> {
    pub(crate) fn create(node: &Node<ipc::Service>, service: &str) -> Result<Self, PortError> {
        let (pubsub, event) = open_services::<T>(node, service)?;
        let subscriber =
            pubsub
                .subscriber_builder()
                .create()
                .map_err(|error| PortError::Subscriber {
                    service: service.to_owned(),
                    error,
                })?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|error| PortError::Listener {
                service: format!("{service}/event"),
                error,
            })?;
        Ok(Self {
            subscriber,
            listener,
            _services: (pubsub, event),
            next_sequence: Cell::new(None),
            lost: Cell::new(0),
            _payload: PhantomData,
        })
    }

    /// The next queued frame, if any. Allocation-free. Takes `&self`, so
    /// that the listener can stay attached to a WaitSet meanwhile.
    pub fn receive(&self) -> Result<Option<Received<T>>, ReceiveFrameError> {
        let Some(sample) = self
            .subscriber
            .receive()
            .map_err(ReceiveFrameError::Receive)?
        else {
            return Ok(None);
        };
        let received_ns = monotonic_ns();
        let header = sample.payload().header();
        if header.layout_version != T::LAYOUT_VERSION {
            return Err(ReceiveFrameError::LayoutVersion {
                expected: T::LAYOUT_VERSION,
                found: header.layout_version,
            });
        }
        if let Some(expected) = self.next_sequence.get() {
            // A restarted publisher counts from 0 again: not a loss.
            self.lost
                .set(self.lost.get() + header.sequence.saturating_sub(expected));
        }
        self.next_sequence.set(Some(header.sequence + 1));
        Ok(Some(Received {
            sample,
            received_ns,
        }))
    }

    /// Whether a frame is queued, without taking it: for a caller that
    /// polls (spins) instead of waiting. Allocation-free.
    pub fn has_frames(&self) -> Result<bool, ReceiveFrameError> {
        self.subscriber
            .has_samples()
            .map_err(|error| ReceiveFrameError::Receive(ReceiveError::ConnectionFailure(error)))
    }

    /// Waits up to `timeout` for a wake-up; true when at least one event
    /// arrived (then drain [`FrameSubscriber::receive`] until `None`). A
    /// signal (SIGTERM, SIGINT) ends the wait early with `false`, so that
    /// the caller can look at its shutdown flag.
    pub fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(events) => Ok(events > 0),
            Err(ListenerWaitError::InterruptSignal) => Ok(false),
            Err(error) => Err(ReceiveFrameError::Wait(error)),
        }
    }

    /// Takes the pending wake-ups without waiting: call it after a
    /// caller's WaitSet woke on [`FrameSubscriber::listener`], so that the
    /// WaitSet does not wake again for the same events. Allocation-free.
    pub fn clear_wakeups(&self) -> Result<(), ReceiveFrameError> {
        self.listener
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(ReceiveFrameError::Wait)
    }

    /// Frames this subscriber never saw (sequence gaps: its buffer overflowed).
    pub fn frames_lost(&self) -> u64 {
        self.lost.get()
    }

    /// The listener to attach to a caller's WaitSet.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
}
