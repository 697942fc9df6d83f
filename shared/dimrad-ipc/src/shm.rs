//! The shared-memory transport: publishers that write frames in place
//! into loaned iceoryx2 samples, subscribers that wake on an event.
//!
//! Every publish-subscribe service `{prefix}/{topic}` is paired with an
//! event service `{prefix}/{topic}/event`: the publisher notifies
//! [`FRAME_PUBLISHED`] after each send, so a consumer can sleep in a
//! listener or a WaitSet (iceoryx2 WaitSets multiplex listeners, not
//! subscribers). Services carry the payload's layout version as an
//! attribute ([`LAYOUT_VERSION_KEY`]).

use core::mem::MaybeUninit;
use core::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::ReceiveError;
use iceoryx2::prelude::*;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::service::attribute::{AttributeKey, AttributeVerifier};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;

use crate::error::{PortError, PublishError, ReceiveFrameError};
use crate::payload::Payload;
use crate::transport::{
    Held, ReceivePort, SendPort, LOAN_FILL_BYTE, MAX_PUBLISHERS, MAX_SUBSCRIBERS,
};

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
        .map_err(|source| PortError::Event {
            service: event_service,
            source,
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
        source => PortError::PublishSubscribe {
            service: service.to_owned(),
            source,
        },
    }
}

/// Publishers and subscribers of `service` now.
pub(crate) fn connected_ports<T: Payload>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<(usize, usize), PortError> {
    let (pubsub, _event) = open_services::<T>(node, service)?;
    let dynamic = pubsub.dynamic_config();
    Ok((
        dynamic.number_of_publishers(),
        dynamic.number_of_subscribers(),
    ))
}

/// Writes every byte of a loaned sample ([`LOAN_FILL_BYTE`]) in place:
/// no payload is built on the stack, and nothing of an earlier frame in
/// the same chunk is handed out as this one's.
fn init_loan<T: Payload>(
    mut sample: SampleMutUninit<ipc::Service, MaybeUninit<T>, ()>,
) -> SampleMut<ipc::Service, T, ()> {
    // SAFETY: `write_bytes` writes all `size_of::<T>()` bytes of the
    // sample's payload, which iceoryx2 loaned to this publisher alone;
    // `T: Payload` is `bytemuck::Pod`, so that every byte pattern,
    // [`LOAN_FILL_BYTE`]'s included, is a valid `T`: the payload is
    // initialised when `assume_init` is called.
    unsafe {
        sample
            .payload_mut()
            .as_mut_ptr()
            .write_bytes(LOAN_FILL_BYTE, 1);
        sample.assume_init()
    }
}

/// One end of the shared-memory transport on one service: the payload's
/// port (a publisher or a subscriber) and its wake-up's (a notifier or a
/// listener) on the event service, with the factories of both services,
/// which must live as long as the ports.
#[derive(Debug)]
pub(crate) struct ShmPort<T: Payload, Data, Wake> {
    data: Data,
    wake: Wake,
    _services: (PubSubFactory<T>, EventFactory),
}

/// The sending side of the shared-memory transport.
pub(crate) type ShmPublisher<T> =
    ShmPort<T, Publisher<ipc::Service, T, ()>, Notifier<ipc::Service>>;

/// The receiving side of the shared-memory transport.
pub(crate) type ShmSubscriber<T> =
    ShmPort<T, Subscriber<ipc::Service, T, ()>, Listener<ipc::Service>>;

impl<T: Payload, Data, Wake> ShmPort<T, Data, Wake> {
    /// Opens or creates `service` and its event service and makes the two
    /// ports; their errors name the service they failed on.
    fn open<DataError, WakeError>(
        node: &Node<ipc::Service>,
        service: &str,
        data_port: impl FnOnce(&PubSubFactory<T>) -> Result<Data, DataError>,
        data_error: impl FnOnce(String, DataError) -> PortError,
        wake_port: impl FnOnce(&EventFactory) -> Result<Wake, WakeError>,
        wake_error: impl FnOnce(String, WakeError) -> PortError,
    ) -> Result<Self, PortError> {
        let (pubsub, event) = open_services::<T>(node, service)?;
        let data = data_port(&pubsub).map_err(|source| data_error(service.to_owned(), source))?;
        let wake =
            wake_port(&event).map_err(|source| wake_error(format!("{service}/event"), source))?;
        Ok(Self {
            data,
            wake,
            _services: (pubsub, event),
        })
    }
}

impl<T: Payload> ShmPublisher<T> {
    /// A publisher and a notifier on `service`.
    pub(crate) fn create(node: &Node<ipc::Service>, service: &str) -> Result<Self, PortError> {
        Self::open(
            node,
            service,
            |pubsub| pubsub.publisher_builder().create(),
            |service, source| PortError::Publisher { service, source },
            |event| event.notifier_builder().create(),
            |service, source| PortError::Notifier { service, source },
        )
    }
}

impl<T: Payload> ShmSubscriber<T> {
    /// A subscriber and a listener on `service`.
    pub(crate) fn create(node: &Node<ipc::Service>, service: &str) -> Result<Self, PortError> {
        Self::open(
            node,
            service,
            |pubsub| pubsub.subscriber_builder().create(),
            |service, source| PortError::Subscriber { service, source },
            |event| event.listener_builder().create(),
            |service, source| PortError::Listener { service, source },
        )
    }
}

impl<T: Payload> SendPort<T> for ShmPublisher<T> {
    fn send_with(&mut self, write: &mut dyn FnMut(&mut T)) -> Result<(), PublishError> {
        let uninit = self.data.loan_uninit().map_err(PublishError::Loan)?;
        let mut sample = init_loan(uninit);
        write(sample.payload_mut());
        sample.send().map_err(PublishError::Send)?;
        self.wake
            .notify_with_custom_event_id(FRAME_PUBLISHED)
            .map_err(PublishError::Notify)?;
        Ok(())
    }

    fn allocations_per_send(&self) -> u64 {
        ICEORYX2_ALLOCATIONS_PER_LOAN
    }
}

impl<T: Payload> ReceivePort<T> for ShmSubscriber<T> {
    fn receive(&self) -> Result<Option<Held<T>>, ReceiveFrameError> {
        Ok(self
            .data
            .receive()
            .map_err(ReceiveFrameError::Receive)?
            .map(Held::SharedMemory))
    }

    fn has_frames(&self) -> Result<bool, ReceiveFrameError> {
        self.data
            .has_samples()
            .map_err(|error| ReceiveFrameError::Receive(ReceiveError::ConnectionFailure(error)))
    }

    fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        match self.wake.timed_wait(|_| {}, timeout) {
            Ok(events) => Ok(events > 0),
            Err(ListenerWaitError::InterruptSignal) => Ok(false),
            Err(error) => Err(ReceiveFrameError::Wait(error)),
        }
    }

    fn clear_wakeups(&self) -> Result<(), ReceiveFrameError> {
        self.wake
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(ReceiveFrameError::Wait)
    }

    fn wake_fd(&self) -> i32 {
        // SAFETY: only reads the number; the listener keeps the descriptor
        // open as long as this subscriber lives.
        unsafe { self.wake.file_descriptor().native_handle() }
    }
}
