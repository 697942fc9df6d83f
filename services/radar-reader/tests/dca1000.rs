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
