//! A publisher and a subscriber on two threads, both as fast as they go,
//! through iceoryx2's lock-free shared-memory queues, the publisher at most
//! a subscriber's buffer ahead: every frame the subscriber takes is whole
//! (no field left from the frame its chunk held before), the frames come in
//! order, and none is lost.
//!
//! x86-64 orders stores strongly, and qemu-user on it runs aarch64 code
//! with the host's ordering, so there this mainly checks the bookkeeping.
//! On an aarch64 board, where stores become visible out of order unless
//! release/acquire pairs order them, it checks that a frame's contents are
//! visible to the subscriber before the publisher's index says the frame is
//! there (docs/deployment.md, "What emulation cannot show"). The test binary
//! carries the shipped iceoryx2 settings, so it runs on a board by itself.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Barrier;
use std::time::{Duration, Instant};

use dimrad_ipc::payload::{Payload, PointCloudFrame, MAX_POINTS};
use dimrad_ipc::trace::Stage;
use dimrad_ipc::{Ipc, IpcSettings, Transport};

/// Frames published, each through one of the few chunks in use.
const FRAMES: u64 = 10_000;

/// How far the publisher may run ahead of the subscriber: its buffer, so
/// that no frame is lost and chunks are reused as soon as they are free.
const WINDOW: u64 = PointCloudFrame::SUBSCRIBER_BUFFER as u64;

/// How long the subscriber waits for the last frame before it fails.
const RECEIVE_TIMEOUT: Duration = Duration::from_secs(120);

/// The shipped iceoryx2 settings, built into the test binary.
const ICEORYX2_CONFIG: &str = include_str!("../../../config/iceoryx2.toml");

/// Settings of a run labelled `label` on shared memory, with the shipped
/// iceoryx2 settings written into `dir`.
fn shared_memory_settings(dir: &Path, label: &str) -> IpcSettings {
    let iceoryx2_config = dir.join("iceoryx2.toml");
    std::fs::write(&iceoryx2_config, ICEORYX2_CONFIG).unwrap();
    IpcSettings {
        iceoryx2_config,
        transport: Transport::SharedMemory,
        ..IpcSettings::isolated(label)
    }
}

/// The bit pattern every field of point `point` of frame `index` carries.
fn tag(index: u64, point: usize) -> u32 {
    (index as u32).wrapping_mul(0x9E37_79B9) ^ (point as u32)
}

/// Writes frame `index` into every field the check reads: all points of
/// the frame, each on its own bit pattern.
fn fill(frame: &mut PointCloudFrame, index: u64) {
    frame.header.frame_index = index;
    frame.device_frame_number = !index;
    frame.point_count = MAX_POINTS as u32;
    for (point_index, point) in frame.points.iter_mut().enumerate() {
        let bits = f32::from_bits(tag(index, point_index));
        point.x_m = bits;
        point.y_m = bits;
        point.z_m = bits;
        point.velocity_mps = bits;
        point.snr_db = bits;
    }
}

/// The first field of `frame` that does not belong to its frame index.
fn torn_field(frame: &PointCloudFrame) -> Option<String> {
    let index = frame.header.frame_index;
    if frame.device_frame_number != !index {
        return Some(format!("device_frame_number {}", frame.device_frame_number));
    }
    if frame.point_count != MAX_POINTS as u32 {
        return Some(format!("point_count {}", frame.point_count));
    }
    for (point_index, point) in frame.points.iter().enumerate() {
        let expected = tag(index, point_index);
        let fields = [
            point.x_m,
            point.y_m,
            point.z_m,
            point.velocity_mps,
            point.snr_db,
        ];
        if let Some(field) = fields.iter().find(|field| field.to_bits() != expected) {
            return Some(format!(
                "point {point_index}: {:#010x} instead of {expected:#010x}",
                field.to_bits()
            ));
        }
    }
    None
}

/// What the subscriber saw.
struct Seen {
    /// The sequence of the first frame received.
    first: u64,
    received: u64,
    lost: u64,
}

/// Takes frames until the last one, checking each, and stores in `done`
/// how many it has taken; fails on a torn frame, a sequence out of order,
/// or no last frame within [`RECEIVE_TIMEOUT`].
fn subscribe(settings: &IpcSettings, ready: &Barrier, done: &AtomicU64) -> Seen {
    let ipc = Ipc::open(settings, "ordering-subscriber").unwrap();
    let subscriber = ipc.subscriber::<PointCloudFrame>().unwrap();
    ready.wait();
    let deadline = Instant::now() + RECEIVE_TIMEOUT;
    let mut received = 0;
    let mut first = None;
    let mut previous_sequence: Option<u64> = None;
    loop {
        assert!(
            Instant::now() < deadline,
            "the last frame did not arrive within {RECEIVE_TIMEOUT:?} ({received} received)"
        );
        // Polling, not waiting: the subscriber reads while the publisher
        // writes.
        let Some(frame) = subscriber.receive().unwrap() else {
            std::thread::yield_now();
            continue;
        };
        received += 1;
        let sequence = frame.header.sequence;
        assert_eq!(
            sequence, frame.header.frame_index,
            "the header's sequence and frame index disagree"
        );
        if let Some(torn) = torn_field(&frame) {
            panic!("frame {sequence} arrived torn: {torn}");
        }
        assert!(
            previous_sequence.is_none_or(|previous| sequence > previous),
            "frame {sequence} after frame {previous_sequence:?}"
        );
        first.get_or_insert(sequence);
        previous_sequence = Some(sequence);
        done.store(sequence + 1, Ordering::Release);
        if sequence == FRAMES - 1 {
            return Seen {
                first: first.unwrap_or(sequence),
                received,
                lost: subscriber.frames_lost(),
            };
        }
    }
}

#[test]
fn frames_racing_through_shared_memory_arrive_whole_and_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let settings = shared_memory_settings(dir.path(), "ordering-stress");
    let ready = Barrier::new(2);
    let done = AtomicU64::new(0);
    let seen = std::thread::scope(|scope| {
        let subscriber = scope.spawn(|| subscribe(&settings, &ready, &done));
        let ipc = Ipc::open(&settings, "ordering-publisher").unwrap();
        let mut publisher = ipc
            .publisher::<PointCloudFrame>(Stage::ReaderPublish)
            .unwrap();
        ready.wait();
        for index in 0..FRAMES {
            while index >= done.load(Ordering::Acquire) + WINDOW {
                assert!(!subscriber.is_finished(), "the subscriber stopped early");
                std::thread::yield_now();
            }
            let sequence = publisher.publish(|frame| fill(frame, index)).unwrap();
            assert_eq!(sequence, index);
        }
        subscriber.join().expect("the subscriber thread panicked")
    });
    eprintln!(
        "{FRAMES} frames published: {} received whole and in order, {} lost",
        seen.received, seen.lost
    );
    assert_eq!((seen.first, seen.received, seen.lost), (0, FRAMES, 0));
}

#[test]
fn the_check_finds_a_field_of_another_frame() {
    let dir = tempfile::tempdir().unwrap();
    let ipc = Ipc::open(
        &shared_memory_settings(dir.path(), "ordering-check"),
        "ordering-check",
    )
    .unwrap();
    let subscriber = ipc.subscriber::<PointCloudFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<PointCloudFrame>(Stage::ReaderPublish)
        .unwrap();
    publisher.publish(|frame| fill(frame, 0)).unwrap();
    publisher
        .publish(|frame| {
            fill(frame, 1);
            frame.points[MAX_POINTS - 1].snr_db = f32::from_bits(tag(0, MAX_POINTS - 1));
        })
        .unwrap();
    let whole = subscriber.receive().unwrap().expect("frame 0");
    assert_eq!(torn_field(&whole), None);
    drop(whole);
    let torn = subscriber.receive().unwrap().expect("frame 1");
    let found = torn_field(&torn).expect("the stale field is found");
    assert!(found.starts_with("point 511:"), "{found}");
}
