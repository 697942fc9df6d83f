//! The consumer API against real iceoryx2 services: events arrive with the
//! consumer's stamp, all three receive modes, and a layout mismatch fails
//! clearly.

use core::time::Duration;

use dimrad_client::{ConnectError, Payload, Stage, StairEvent, StairEvents, StairStatus};
use dimrad_ipc::events::StairDimensionsMsg;
use dimrad_ipc::port::{version_value, LAYOUT_VERSION_KEY};
use dimrad_ipc::{Ipc, IpcSettings};
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeSpecifier, AttributeValue};

fn settings() -> IpcSettings {
    IpcSettings::isolated("client-test")
}

#[test]
fn events_arrive_in_every_receive_mode_with_the_consumer_stamp() {
    let settings = settings();
    let ipc = Ipc::open(&settings, "client-test-worker").unwrap();
    let events = StairEvents::open(&settings, "client-test-consumer").unwrap();
    let mut publisher = ipc.publisher::<StairEvent>(Stage::EventPublish).unwrap();
    assert!(events.try_receive().unwrap().is_none());
    assert!(events
        .receive_timeout(Duration::from_millis(20))
        .unwrap()
        .is_none());
    for frame in 0..3u64 {
        publisher
            .publish(|event| {
                *event = StairEvent {
                    header: event.header,
                    status: StairStatus::Stairs as u32,
                    fused: StairDimensionsMsg::new(30.0, 16.0),
                    ..StairEvent::EMPTY
                };
                event.header.frame_index = frame;
            })
            .unwrap();
    }
    let first = events.receive().unwrap();
    let second = events
        .receive_timeout(Duration::from_secs(1))
        .unwrap()
        .unwrap();
    let third = events.try_receive().unwrap().unwrap();
    assert_eq!(
        [first, second, third].map(|e| e.header.frame_index),
        [0, 1, 2]
    );
    assert_eq!(third.fused.get(), Some((30.0, 16.0)));
    assert_eq!(third.stair_status(), Some(StairStatus::Stairs));
    let trace = third.header.trace;
    assert!(trace
        .between_ns(Stage::EventPublish, Stage::ConsumerReceive)
        .is_some());
    assert_eq!(events.events_lost(), 0);
}

#[test]
fn a_system_of_another_layout_version_is_refused_clearly() {
    let settings = settings();
    let ipc = Ipc::open(&settings, "client-test-old-system").unwrap();
    let name = ServiceName::new(&ipc.service_name::<StairEvent>()).unwrap();
    let attributes = AttributeSpecifier::new()
        .define(
            &AttributeKey::new(LAYOUT_VERSION_KEY.as_bytes()).unwrap(),
            &AttributeValue::new(version_value(999).as_bytes()).unwrap(),
        )
        .unwrap();
    let _old = ipc
        .node()
        .service_builder(&name)
        .publish_subscribe::<StairEvent>()
        .subscriber_max_buffer_size(<StairEvent as Payload>::SUBSCRIBER_BUFFER)
        .create_with_attributes(&attributes)
        .unwrap();
    let error = StairEvents::open(&settings, "client-test-consumer").unwrap_err();
    assert!(
        matches!(&error, ConnectError::LayoutMismatch { expected: 2, found } if found == "999"),
        "{error:?}"
    );
    assert_eq!(
        error.to_string(),
        "the running system's stair events have layout version 999, this consumer was built \
         for version 2: rebuild the consumer against the same DimRad version"
    );
}
