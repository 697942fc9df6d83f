//! What only the copying Unix-socket transport has: datagrams from other
//! senders, port counting by bound names, the socket as a WaitSet wake-up,
//! and its name-length limit. What both transports share is in `ipc.rs`.

use core::time::Duration;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};

use dimrad_ipc::payload::ImuSample;
use dimrad_ipc::port::{Connections, PortError, ReceiveFrameError};
use dimrad_ipc::trace::Stage;
use dimrad_ipc::{Ipc, IpcSettings, Transport};
use iceoryx2::prelude::*;

fn open(label: &str) -> Ipc {
    let settings = IpcSettings {
        transport: Transport::UnixSocket,
        ..IpcSettings::isolated(label)
    };
    Ipc::open(&settings, "socket-test").unwrap()
}

#[test]
fn a_datagram_that_is_not_a_frame_is_skipped_and_counted() {
    let ipc = open("sock-junk");
    let subscriber = ipc.subscriber::<ImuSample>().unwrap();
    let mut publisher = ipc.publisher::<ImuSample>(Stage::ReaderPublish).unwrap();
    // Another local process writing to the subscriber's name.
    let name = format!("dimrad/{}/s0", ipc.service_name::<ImuSample>());
    let address = SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
    let stranger = UnixDatagram::unbound().unwrap();
    stranger.send_to_addr(b"not a frame", &address).unwrap();
    let too_long = vec![0u8; size_of::<ImuSample>() + 1];
    stranger.send_to_addr(&too_long, &address).unwrap();
    // The right length, another layout version (the first field): skipped,
    // not an error that would stop the caller.
    let mut other_version = vec![0u8; size_of::<ImuSample>()];
    other_version[..4].copy_from_slice(&999u32.to_ne_bytes());
    stranger.send_to_addr(&other_version, &address).unwrap();
    publisher.publish(|sample| sample.header.t_ns = 42).unwrap();
    let sample = subscriber.receive().unwrap().expect("the real frame");
    assert_eq!(sample.header.t_ns, 42);
    assert_eq!(subscriber.datagrams_rejected(), 3);
    assert_eq!(subscriber.frames_lost(), 0);
    assert!(subscriber.receive().unwrap().is_none());
}

#[test]
fn connections_count_the_bound_ports_and_forget_a_closed_one() {
    let ipc = open("sock-count");
    let count = || ipc.connections::<ImuSample>().unwrap();
    assert_eq!(
        count(),
        Connections {
            publishers: 0,
            subscribers: 0
        }
    );
    let first = ipc.subscriber::<ImuSample>().unwrap();
    let second = ipc.subscriber::<ImuSample>().unwrap();
    let mut publisher = ipc.publisher::<ImuSample>(Stage::ReaderPublish).unwrap();
    assert_eq!(
        count(),
        Connections {
            publishers: 1,
            subscribers: 2
        }
    );
    // A closed (or killed) subscriber's name is gone at once; the
    // publisher passes over it.
    drop(first);
    assert_eq!(count().subscribers, 1);
    publisher.publish(|sample| sample.header.t_ns = 7).unwrap();
    assert_eq!(second.receive().unwrap().unwrap().header.t_ns, 7);
}

#[test]
fn a_waitset_wakes_on_the_socket_and_every_subscriber_gets_every_frame() {
    let ipc = open("sock-wait");
    let woken = ipc.subscriber::<ImuSample>().unwrap();
    let other = ipc.subscriber::<ImuSample>().unwrap();
    let mut publisher = ipc.publisher::<ImuSample>(Stage::ReaderPublish).unwrap();
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let guard = waitset.attach_notification(woken.wake_source()).unwrap();
    for t_ns in 1..=3 {
        publisher
            .publish(|sample| sample.header.t_ns = t_ns)
            .unwrap();
    }
    let mut wake_ups = 0;
    waitset
        .wait_and_process_once_with_timeout(
            |id| {
                if id.has_event_from(&guard) {
                    wake_ups += 1;
                }
                CallbackProgression::Continue
            },
            Duration::from_secs(1),
        )
        .unwrap();
    assert_eq!(wake_ups, 1);
    // Taking the wake-up moves the frames off the socket: the WaitSet
    // does not wake again for them.
    woken.clear_wakeups().unwrap();
    waitset
        .wait_and_process_once_with_timeout(
            |_| {
                wake_ups += 1;
                CallbackProgression::Continue
            },
            Duration::from_millis(20),
        )
        .unwrap();
    assert_eq!(wake_ups, 1);
    for subscriber in [&woken, &other] {
        let mut times = Vec::new();
        while let Some(sample) = subscriber.receive().unwrap() {
            times.push(sample.header.t_ns);
        }
        assert_eq!(times, [1, 2, 3]);
    }
}

#[test]
fn a_prefix_too_long_for_a_socket_name_is_a_clear_error() {
    let settings = IpcSettings {
        transport: Transport::UnixSocket,
        service_prefix: "p".repeat(100),
        ..IpcSettings::isolated("unused")
    };
    let ipc = Ipc::open(&settings, "socket-test").unwrap();
    let error = ipc.subscriber::<ImuSample>().unwrap_err();
    assert!(matches!(error, PortError::Socket { .. }), "{error:?}");
    assert!(
        error.to_string().contains("longer than the 107 bytes"),
        "{error}"
    );
}

#[test]
fn a_caller_holding_frames_while_the_queue_is_full_loses_none() {
    use dimrad_ipc::payload::RadarCubeFrame;
    let ipc = open("sock-hold");
    let subscriber = ipc.subscriber::<RadarCubeFrame>().unwrap();
    let mut publisher = ipc
        .publisher::<RadarCubeFrame>(Stage::ReaderPublish)
        .unwrap();
    let mut publish = |index: u64| {
        publisher
            .publish(|cube| cube.header.frame_index = index)
            .unwrap();
    };
    (0..4).for_each(&mut publish);
    // Held as the worker holds the frame that waits for its IMU sample.
    let first = subscriber.receive().unwrap().unwrap();
    let second = subscriber.receive().unwrap().unwrap();
    // Fills the queue (4) while both spare buffers are held.
    (4..6).for_each(&mut publish);
    subscriber.clear_wakeups().unwrap();
    // A third frame held at once is refused, as on shared memory.
    let error = subscriber.receive().unwrap_err();
    assert!(
        matches!(
            error,
            ReceiveFrameError::Receive(iceoryx2::port::ReceiveError::ExceedsMaxBorrows)
        ),
        "{error:?}"
    );
    let mut indices = vec![first.header.frame_index, second.header.frame_index];
    drop((first, second));
    while let Some(cube) = subscriber.receive().unwrap() {
        indices.push(cube.header.frame_index);
    }
    assert_eq!(indices, [0, 1, 2, 3, 4, 5]);
    assert_eq!(subscriber.frames_lost(), 0);
}

#[test]
fn a_name_that_refuses_frames_does_not_cut_off_the_other_subscribers() {
    let ipc = open("sock-squat");
    // A squatter on the first subscriber name: a datagram socket connected
    // elsewhere, to which the kernel refuses every send (EPERM).
    let name = format!("dimrad/{}/s0", ipc.service_name::<ImuSample>());
    let squatter =
        UnixDatagram::bind_addr(&SocketAddr::from_abstract_name(name.as_bytes()).unwrap()).unwrap();
    let target_name = format!("dimrad-test-{}-elsewhere", std::process::id());
    let target_address = SocketAddr::from_abstract_name(target_name.as_bytes()).unwrap();
    let _target = UnixDatagram::bind_addr(&target_address).unwrap();
    squatter.connect_addr(&target_address).unwrap();
    let subscriber = ipc.subscriber::<ImuSample>().unwrap();
    let mut publisher = ipc.publisher::<ImuSample>(Stage::ReaderPublish).unwrap();
    for t_ns in [5, 6] {
        publisher
            .publish(|sample| sample.header.t_ns = t_ns)
            .unwrap();
    }
    assert_eq!(subscriber.receive().unwrap().unwrap().header.t_ns, 5);
    let second = subscriber.receive().unwrap().unwrap();
    assert_eq!((second.header.t_ns, second.header.sequence), (6, 1));
    assert_eq!(subscriber.frames_lost(), 0);
}

#[test]
fn a_frame_sent_by_another_user_is_skipped_and_counted() {
    use std::os::unix::process::CommandExt;

    use dimrad_ipc::payload::Payload;

    let ipc = open("sock-user");
    let subscriber = ipc.subscriber::<ImuSample>().unwrap();
    let name = format!("dimrad/{}/s0", ipc.service_name::<ImuSample>());
    // A whole frame of this build, as a forger would write it.
    let mut frame = vec![0u8; size_of::<ImuSample>()];
    frame[..4].copy_from_slice(&<ImuSample as Payload>::LAYOUT_VERSION.to_ne_bytes());
    // SAFETY: getuid cannot fail.
    if unsafe { libc::getuid() } != 0 {
        eprintln!("not root: cannot send as another user; only this user's frame is checked");
    } else {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.bin");
        std::fs::write(&path, &frame).unwrap();
        std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o644))
            .unwrap();
        std::fs::set_permissions(
            dir.path(),
            std::os::unix::fs::PermissionsExt::from_mode(0o755),
        )
        .unwrap();
        let script = "import socket, sys\n\
                      s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)\n\
                      s.sendto(open(sys.argv[1], 'rb').read(), b'\\0' + sys.argv[2].encode())\n";
        let status = std::process::Command::new("python3")
            .args(["-c", script])
            .arg(&path)
            .arg(&name)
            .uid(65534)
            .gid(65534)
            .status()
            .expect("python3 runs");
        assert!(status.success(), "the forger could not send: {status}");
        std::thread::sleep(Duration::from_millis(50));
        assert!(subscriber.receive().unwrap().is_none());
        assert_eq!(subscriber.datagrams_rejected(), 1);
    }
    // The same bytes from this user are a frame.
    let address = SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
    UnixDatagram::unbound()
        .unwrap()
        .send_to_addr(&frame, &address)
        .unwrap();
    assert!(subscriber.receive().unwrap().is_some());
}
