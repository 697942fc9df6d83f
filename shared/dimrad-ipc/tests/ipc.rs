//! Publish-subscribe through real iceoryx2 shared memory, and through the
//! copying Unix-socket transport (with the `unix-socket` feature): frames
//! arrive intact, every byte of a loaned frame is written before the
//! publisher's code sees it, overflows are counted, versions are checked,
//! and the per-frame paths allocate nothing.

use core::time::Duration;
use std::path::PathBuf;

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_ipc::payload::{ImuSample, Payload, PointCloudFrame, RadarCubeFrame, SourceKind};
use dimrad_ipc::port::{
    version_value, PortError, ICEORYX2_ALLOCATIONS_PER_LOAN, LAYOUT_VERSION_KEY, LOAN_FILL_BYTE,
};
use dimrad_ipc::trace::Stage;
use dimrad_ipc::{Ipc, IpcSettings, Transport};
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeSpecifier, AttributeValue};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn settings() -> IpcSettings {
    IpcSettings::isolated("ipc-test")
}

/// Every transport of this build, each with its own prefix.
fn each_transport() -> Vec<IpcSettings> {
    let mut transports = vec![Transport::SharedMemory];
    if cfg!(feature = "unix-socket") {
        transports.push(Transport::UnixSocket);
    }
    transports
        .into_iter()
        .map(|transport| IpcSettings {
            transport,
            ..settings()
        })
        .collect()
}

#[test]
fn a_field_the_publisher_leaves_unwritten_reads_as_the_fill_pattern_not_an_older_frame() {
    for settings in each_transport() {
        unwritten_field(&settings);
    }
}

fn unwritten_field(settings: &IpcSettings) {
    let ipc = Ipc::open(settings, "ipc-test").unwrap();
    let subscriber = ipc.subscriber::<PointCloudFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<PointCloudFrame>(Stage::ReaderPublish)
        .unwrap();
    // Enough frames that shared memory hands out a chunk of an earlier one.
    let fill = u32::from_ne_bytes([LOAN_FILL_BYTE; 4]);
    for frame in 0..8u32 {
        publisher
            .publish(|payload| {
                payload.point_count = 1;
                if frame == 0 {
                    payload.points_dropped = 7;
                    payload.stats.reconnects = 3;
                }
            })
            .unwrap();
        let received = subscriber.receive().unwrap().unwrap();
        assert_eq!(received.point_count, 1);
        if frame > 0 {
            // In debug builds 0xA5A5A5A5, a value no publisher means; in
            // release builds zero: never the earlier frame's 7.
            assert_eq!(received.points_dropped, fill, "{settings:?}");
            assert_eq!(
                received.stats.reconnects,
                u64::from_ne_bytes([LOAN_FILL_BYTE; 8]),
                "{settings:?}"
            );
        }
    }
    assert_eq!(
        LOAN_FILL_BYTE,
        if cfg!(debug_assertions) { 0xA5 } else { 0 }
    );
}

#[cfg(not(feature = "unix-socket"))]
#[test]
fn a_transport_this_build_lacks_is_a_clear_error() {
    let settings = IpcSettings {
        transport: Transport::UnixSocket,
        ..settings()
    };
    let error = Ipc::open(&settings, "ipc-test").unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("the unix-socket transport is not part of this build"),
        "{error}"
    );
}

#[test]
fn a_point_cloud_arrives_intact_and_wakes_the_subscriber() {
    for settings in each_transport() {
        point_cloud_round_trip(&settings);
    }
}

fn point_cloud_round_trip(settings: &IpcSettings) {
    let ipc = Ipc::open(settings, "ipc-test").unwrap();
    let subscriber = ipc.subscriber::<PointCloudFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<PointCloudFrame>(Stage::ReaderPublish)
        .unwrap();
    for frame in 0..3u32 {
        publisher
            .publish(|payload| {
                payload.header.source = SourceKind::Device as u32;
                payload.header.frame_index = u64::from(frame) + 100;
                payload.header.trace.stamp(Stage::AcquisitionComplete, 1);
                payload.point_count = frame + 1;
                for (i, point) in payload.points[..=frame as usize].iter_mut().enumerate() {
                    point.x_m = i as f32;
                    point.y_m = frame as f32;
                }
            })
            .unwrap();
    }
    assert!(subscriber.wait(Duration::from_secs(1)).unwrap());
    for frame in 0..3u32 {
        let received = subscriber.receive().unwrap().expect("a frame");
        assert_eq!(received.header.sequence, u64::from(frame));
        assert_eq!(received.header.frame_index, u64::from(frame) + 100);
        assert_eq!(received.points().len(), frame as usize + 1);
        assert_eq!(received.points()[frame as usize].x_m, frame as f32);
        assert_eq!(
            received.header.trace.get_ns(Stage::AcquisitionComplete),
            Some(1)
        );
        let published = received.header.trace.get_ns(Stage::ReaderPublish).unwrap();
        assert!(received.received_ns() >= published);
    }
    assert!(subscriber.receive().unwrap().is_none());
    assert_eq!(subscriber.frames_lost(), 0);
}

#[test]
fn a_slow_subscriber_loses_the_oldest_frames_and_counts_them() {
    for settings in each_transport() {
        slow_subscriber(&settings);
    }
}

fn slow_subscriber(settings: &IpcSettings) {
    let ipc = Ipc::open(settings, "ipc-test").unwrap();
    let subscriber = ipc.subscriber::<RadarCubeFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<RadarCubeFrame>(Stage::ReaderPublish)
        .unwrap();
    publisher
        .publish(|cube| cube.header.frame_index = 0)
        .unwrap();
    assert_eq!(subscriber.receive().unwrap().unwrap().header.sequence, 0);
    let frames = RadarCubeFrame::SUBSCRIBER_BUFFER as u64 + 3;
    for index in 1..=frames {
        publisher
            .publish(|cube| cube.header.frame_index = index)
            .unwrap();
    }
    let mut seen = 0;
    let mut last = 0;
    while let Some(cube) = subscriber.receive().unwrap() {
        seen += 1;
        last = cube.header.frame_index;
    }
    assert_eq!(
        seen,
        RadarCubeFrame::SUBSCRIBER_BUFFER as u64,
        "{settings:?}"
    );
    assert_eq!(last, frames, "{settings:?}");
    assert_eq!(subscriber.frames_lost(), 3, "{settings:?}");
}

#[test]
fn publishing_allocates_only_iceoryx2s_loan_and_receiving_nothing() {
    for settings in each_transport() {
        allocations_per_frame(&settings);
    }
}

fn allocations_per_frame(settings: &IpcSettings) {
    let ipc = Ipc::open(settings, "ipc-test").unwrap();
    let subscriber = ipc.subscriber::<RadarCubeFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<RadarCubeFrame>(Stage::ReaderPublish)
        .unwrap();
    let imu_subscriber = ipc.subscriber::<ImuSample>().unwrap();
    let mut imu = ipc.publisher::<ImuSample>(Stage::ReaderPublish).unwrap();
    let mut cycle = |index: u64| {
        publisher
            .publish(|cube| {
                cube.header.frame_index = index;
                // The shipped profile: 16 samples × 4 RX × 2 TX × 72 loops.
                (cube.samples_per_chirp, cube.rx_channels) = (16, 4);
                (cube.tx_channels, cube.loops) = (2, 72);
                cube.samples[..9216]
                    .iter_mut()
                    .for_each(|s| s.re = index as i16);
            })
            .unwrap();
        imu.publish(|sample| sample.accel_mps2 = [0.0, 0.0, 9.81])
            .unwrap();
        let cube = subscriber.receive().unwrap().unwrap();
        assert_eq!(cube.samples[9215].re, index as i16);
        drop(cube);
        drop(imu_subscriber.receive().unwrap().unwrap());
    };
    cycle(0);
    cycle(1);
    // Our code allocates nothing; iceoryx2 0.10 allocates one reference
    // count per loaned sample (two loans per cycle), the sockets nothing.
    let per_loan = match settings.transport {
        Transport::SharedMemory => ICEORYX2_ALLOCATIONS_PER_LOAN,
        Transport::UnixSocket => 0,
    };
    let counted = allocations_during(|| (2..200).for_each(&mut cycle));
    assert_eq!(counted, 198 * 2 * per_loan, "cycle, {settings:?}");
    let counted = allocations_during(|| {
        publisher
            .publish(|cube| cube.header.frame_index = 7)
            .unwrap();
    });
    assert_eq!(counted, per_loan, "publish, {settings:?}");
    assert_eq!(publisher.allocations_per_publish(), per_loan);
    let counted = allocations_during(|| drop(subscriber.receive().unwrap().unwrap()));
    assert_eq!(counted, 0, "receive, {settings:?}");
}

#[test]
fn a_service_of_another_layout_version_is_refused_with_a_clear_error() {
    let settings = settings();
    let ipc = Ipc::open(&settings, "ipc-test").unwrap();
    // What an older build would have created: the same type, version 999.
    let name = ServiceName::new(&ipc.service_name::<ImuSample>()).unwrap();
    let attributes = AttributeSpecifier::new()
        .define(
            &AttributeKey::new(LAYOUT_VERSION_KEY.as_bytes()).unwrap(),
            &AttributeValue::new(version_value(999).as_bytes()).unwrap(),
        )
        .unwrap();
    let _old = ipc
        .node()
        .service_builder(&name)
        .publish_subscribe::<ImuSample>()
        .max_publishers(2)
        .max_subscribers(8)
        .subscriber_max_buffer_size(ImuSample::SUBSCRIBER_BUFFER)
        .create_with_attributes(&attributes)
        .unwrap();
    let error = ipc.subscriber::<ImuSample>().unwrap_err();
    assert!(
        matches!(&error, PortError::LayoutVersionMismatch { expected: 1, found, .. } if found == "999"),
        "{error:?}"
    );
    assert_eq!(
        error.to_string(),
        format!(
            "service \"{}/imu/samples\" carries payload layout version 999, this program was \
             built for version 1: rebuild and restart every DimRad process together",
            settings.service_prefix
        )
    );
}

#[test]
fn a_missing_config_file_and_a_bad_prefix_are_clear_errors() {
    let missing = IpcSettings {
        iceoryx2_config: PathBuf::from("/nonexistent/iceoryx2.toml"),
        ..settings()
    };
    let error = Ipc::open(&missing, "ipc-test").unwrap_err();
    assert!(error
        .to_string()
        .starts_with("iceoryx2 configuration \"/nonexistent/iceoryx2.toml\""));
    let bad_prefix = IpcSettings {
        service_prefix: "a/b".into(),
        ..settings()
    };
    assert_eq!(
        Ipc::open(&bad_prefix, "ipc-test").unwrap_err().to_string(),
        "service prefix \"a/b\" must be non-empty and free of '/'"
    );
}
