//! The `dca1000` source against a simulated DCA1000 on loopback UDP:
//! complete frames arrive bit-exact and in order, a dropped packet marks
//! its frame incomplete and is counted (a frame finished only after newer
//! ones were published is not published: frames stay in order),
//! reordering is absorbed.

mod common;

use std::collections::BTreeSet;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use common::{
    receive, shipped_cfg, shipped_layout, start_reader, stream_of, subscribe, test_cube, unique_ipc,
};
use dimrad_devices::dca1000::{Dca1000Emulator, Dca1000Options, DEFAULT_PAYLOAD_BYTES};
use dimrad_devices::harness::ServiceProcess;
use dimrad_ipc::payload::{as_complex, RadarCubeFrame, SourceKind};

fn free_loopback_port() -> SocketAddr {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}

#[test]
fn frames_arrive_bit_exact_in_order_and_lost_packets_are_flagged_or_counted() {
    let layout = shipped_layout();
    let frames = 8;
    let target = free_loopback_port();
    let ipc = unique_ipc("dca");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    let reader = start_reader(
        &ipc,
        &[
            "--source",
            "dca1000",
            "--radar-cfg",
            &shipped_cfg(),
            "--dca-bind",
            &target.to_string(),
            "--dca-source",
            "127.0.0.1:0",
        ],
    );
    // Give the reader time to bind before the board starts sending.
    std::thread::sleep(Duration::from_millis(300));
    let packets_per_frame = layout.frame_bytes().div_ceil(DEFAULT_PAYLOAD_BYTES) as u32;
    // Frames 3 and 7 lose one packet each; frame 5 has two packets swapped.
    // Frame 3 is finished only when frame 6 arrives, after frames 4 and 5
    // were published whole: it is counted, not published. Frame 7, the
    // last, is finished by the idle flush, in order: published incomplete.
    let lost = [3 * packets_per_frame + 4, 7 * packets_per_frame + 4];
    let _board = Dca1000Emulator::start(
        stream_of(layout, frames),
        Dca1000Options {
            target,
            frame_bytes: layout.frame_bytes(),
            frame_period: Duration::from_millis(20),
            payload_bytes: DEFAULT_PAYLOAD_BYTES,
            drop_sequences: BTreeSet::from(lost),
            swap_after_sequences: BTreeSet::from([5 * packets_per_frame + 2]),
        },
    )
    .unwrap();
    let mut seen = Vec::new();
    let received = receive(
        &mut subscriber,
        frames - 1,
        Duration::from_secs(10),
        |cube| {
            let index = cube.header.frame_index as usize;
            assert_eq!(cube.header.source, SourceKind::Dca1000 as u32);
            assert_eq!(cube.layout(), Some(layout));
            if index == 7 {
                assert!(!cube.is_complete());
                assert_eq!(cube.missing_bytes as usize, DEFAULT_PAYLOAD_BYTES);
            } else {
                assert!(cube.is_complete(), "frame {index}");
                assert_eq!(
                    as_complex(cube.samples()),
                    test_cube(layout, index).as_slice(),
                    "frame {index}"
                );
            }
            seen.push(index);
        },
    );
    assert_eq!(received, frames - 1, "frames seen: {seen:?}");
    let expected: Vec<usize> = (0..frames).filter(|&i| i != 3).collect();
    assert_eq!(seen, expected, "in order, without frame 3");
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    assert_eq!(summary["frames_incomplete"], 2, "{summary}");
    assert_eq!(summary["frames_complete"], frames as u64 - 2, "{summary}");
    assert_eq!(summary["frames_out_of_order"], 1, "{summary}");
    assert_eq!(summary["frames_published"], frames as u64 - 1, "{summary}");
    assert_eq!(summary["udp_packets_lost"], 2, "{summary}");
    assert_eq!(summary["steady_state_allocations"], 0, "{summary}");
}

fn board(target: SocketAddr, frames: usize) -> Dca1000Emulator {
    let layout = shipped_layout();
    Dca1000Emulator::start(
        stream_of(layout, frames),
        Dca1000Options {
            target,
            frame_bytes: layout.frame_bytes(),
            frame_period: Duration::from_millis(20),
            payload_bytes: DEFAULT_PAYLOAD_BYTES,
            drop_sequences: BTreeSet::new(),
            swap_after_sequences: BTreeSet::new(),
        },
    )
    .unwrap()
}

fn dca_reader(ipc: &dimrad_ipc::IpcSettings, target: SocketAddr) -> ServiceProcess {
    start_reader(
        ipc,
        &[
            "--source",
            "dca1000",
            "--radar-cfg",
            &shipped_cfg(),
            "--dca-bind",
            &target.to_string(),
            "--dca-source",
            "127.0.0.1:0",
        ],
    )
}

#[test]
fn datagrams_of_other_senders_are_counted_dropped_and_logged_once_a_second() {
    let frames = 60;
    let target = free_loopback_port();
    let ipc = unique_ipc("dca-foreign");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    let reader = dca_reader(&ipc, target);
    std::thread::sleep(Duration::from_millis(300));
    let _board = board(target, frames);
    // Another host (127.0.0.2) floods the port with plausible-looking raw
    // packets: sequence numbers and byte counts of the stream's range.
    let flood = std::thread::spawn(move || {
        let foreign = UdpSocket::bind("127.0.0.2:0").unwrap();
        let start = std::time::Instant::now();
        let mut sent = 0u64;
        for batch in 0..100u32 {
            for i in 0..50u32 {
                let mut datagram = vec![0u8; 64];
                let sequence = batch * 50 + i;
                datagram[..4].copy_from_slice(&sequence.to_le_bytes());
                datagram[4..8].copy_from_slice(&(sequence * 54).to_le_bytes());
                if foreign.send_to(&datagram, target).is_ok() {
                    sent += 1;
                }
            }
            std::thread::sleep(Duration::from_millis(15));
        }
        (sent, start.elapsed().as_secs_f64())
    });
    let mut indices = Vec::new();
    receive(&mut subscriber, frames, Duration::from_secs(10), |cube| {
        assert!(cube.is_complete(), "frame {}", cube.header.frame_index);
        indices.push(cube.header.frame_index);
    });
    assert_eq!(indices, (0..frames as u64).collect::<Vec<_>>());
    let (sent, flood_s) = flood.join().unwrap();
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    let summary = finished.summary();
    let counted = summary["udp_foreign_datagrams"].as_u64().unwrap();
    // Loopback keeps them all unless the kernel's buffer overflowed.
    assert!(
        counted <= sent && counted >= sent * 9 / 10,
        "{counted} of {sent}"
    );
    assert_eq!(summary["udp_packets_lost"], 0, "{summary}");
    assert_eq!(summary["udp_implausible_packets"], 0, "{summary}");
    let lines = finished.stderr.matches("DCA1000 stream faults").count();
    assert!(
        lines >= 1 && lines as f64 <= flood_s + 2.0,
        "{lines} log lines in {flood_s:.1} s"
    );
}

#[test]
fn a_reader_joining_a_running_stream_counts_nothing_before_it_as_lost() {
    let target = free_loopback_port();
    let ipc = unique_ipc("dca-join");
    let (_node, mut subscriber) = subscribe::<RadarCubeFrame>(&ipc);
    // The board streams before the reader runs.
    let board = board(target, 200);
    std::thread::sleep(Duration::from_millis(400));
    let reader = dca_reader(&ipc, target);
    let mut indices = Vec::new();
    receive(&mut subscriber, 20, Duration::from_secs(10), |cube| {
        assert!(cube.is_complete(), "frame {}", cube.header.frame_index);
        indices.push(cube.header.frame_index);
    });
    assert!(indices.len() >= 20, "{indices:?}");
    assert!(indices[0] > 0, "{indices:?}");
    assert!(
        indices.windows(2).all(|pair| pair[1] == pair[0] + 1),
        "{indices:?}"
    );
    let finished = reader.terminate();
    drop(board);
    let summary = finished.summary();
    assert_eq!(summary["udp_packets_lost"], 0, "{summary}");
    assert_eq!(summary["udp_frames_without_data"], 0, "{summary}");
}
