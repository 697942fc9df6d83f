//! Faults while the whole system runs (docs/faults.md): `dimrad run
//! --source dca1000` starts the real binaries against a simulated DCA1000
//! on loopback UDP and a simulated WT901 on a pseudo-terminal; the tests
//! pull the Ethernet cable, restart the board, lose bursts of packets,
//! stall the IMU and `kill -9` every service in turn, and check that the
//! system recovers on its own and reports what happened. A last test
//! leaves an incompatible iceoryx2 service behind a killed process.

use std::collections::BTreeSet;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::{encode_frame, DetectedPoint, EncodeFrame, SdkVersion};
use dimrad_core::wt901::{encode_wt901_packet, Wt901PacketKind};
use dimrad_devices::dca1000::{Dca1000Emulator, Dca1000Options, DEFAULT_PAYLOAD_BYTES};
use dimrad_devices::iwr1642::{CliReplies, Iwr1642Emulator, Iwr1642Options};
use dimrad_devices::wt901::Wt901Emulator;
use dimrad_ipc::events::{DeadlineMiss, DeadlineReport, MissKind};
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::{Ipc, IpcSettings, Transport};
use dimrad_system_tests::{
    assert_nothing_left, child_pids, repo_path, summary, test_ipc, unique_prefix, SystemRun,
};
use serde_json::Value;

/// The shipped profile's frame period.
const FRAME_PERIOD: Duration = Duration::from_millis(100);

fn free_loopback_port() -> SocketAddr {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}

/// Bytes of one raw frame of the shipped profile.
fn frame_bytes() -> usize {
    let text = std::fs::read_to_string(repo_path("config/iwr1642_dimrad.cfg")).unwrap();
    RadarConfig::parse(&text, "iwr1642_dimrad.cfg")
        .unwrap()
        .raw_frame_layout()
        .unwrap()
        .frame_bytes()
}

/// `frames` raw frames of low-level noise, `adc_data.bin` format.
fn adc_stream(frames: usize) -> Vec<u8> {
    let mut state = 0x2545_f491_u32;
    (0..frames * frame_bytes())
        .map(|i| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            // Small values in the low byte, zero high bytes: quiet noise.
            if i % 2 == 0 {
                (state % 16) as u8
            } else {
                0
            }
        })
        .collect()
}

/// One output cycle of a WT901 at rest, tilted 20° nose-down.
fn imu_cycle(_n: u64) -> Vec<u8> {
    let gamma = (-20f32).to_radians();
    let g_counts = 32768.0 / 16.0;
    let accel = [
        (gamma.sin() * g_counts).round() as i16,
        0,
        (gamma.cos() * g_counts).round() as i16,
        2500,
    ];
    let mut bytes = encode_wt901_packet(Wt901PacketKind::Accel, accel).to_vec();
    bytes.extend(encode_wt901_packet(Wt901PacketKind::Gyro, [0, 0, 0, 2500]));
    bytes
}

/// `dimrad run --source dca1000` against the two emulators, with the
/// test's subscriptions to the monitor's outputs.
struct LiveSystem {
    _dir: tempfile::TempDir,
    prefix: String,
    target: SocketAddr,
    imu: Wt901Emulator,
    /// The IWR1642 on its UART, for `--source uart`.
    radar: Option<Iwr1642Emulator>,
    run: SystemRun,
    misses: FrameSubscriber<DeadlineMiss>,
    reports: FrameSubscriber<DeadlineReport>,
    ipc: Ipc,
    gaps: u64,
}

impl LiveSystem {
    /// The system on the DCA1000 (raw cubes over UDP) and the WT901.
    fn start(name: &str) -> Self {
        Self::start_with(name, None, Transport::SharedMemory)
    }

    /// The system on `uart` (the IWR1642 demo's point clouds from
    /// `device`, whose ports are `cli` and `data` in `dir`) and the WT901,
    /// or on the DCA1000 when `uart` is `None`; frames travel on `transport`.
    fn start_with(
        name: &str,
        uart: Option<(tempfile::TempDir, Iwr1642Emulator)>,
        transport: Transport,
    ) -> Self {
        let (dir, radar) = match uart {
            Some((dir, device)) => (dir, Some(device)),
            None => (tempfile::tempdir().unwrap(), None),
        };
        let port = dir.path().join("wt901");
        let imu = Wt901Emulator::start(
            &port,
            Duration::from_millis(5),
            u64::MAX,
            Box::new(imu_cycle),
        )
        .unwrap();
        let target = free_loopback_port();
        let config: PathBuf = dir.path().join("dimrad.toml");
        std::fs::write(
            &config,
            format!(
                "[radar_reader.dca1000]\nbind = \"{target}\"\nsource = \"127.0.0.1:0\"\n\n\
                 [radar_reader.uart]\ncli_port = \"{}\"\ndata_port = \"{}\"\n\
                 data_timeout_ms = 300\n\n[imu_reader]\nport = \"{}\"\n",
                dir.path().join("cli").display(),
                dir.path().join("data").display(),
                port.display()
            ),
        )
        .unwrap();
        let prefix = unique_prefix(name);
        let ipc_settings = IpcSettings {
            transport,
            ..test_ipc(&prefix)
        };
        let ipc = Ipc::open(&ipc_settings, "fault-test").unwrap();
        let misses = ipc.subscriber::<DeadlineMiss>().unwrap();
        let reports = ipc.subscriber::<DeadlineReport>().unwrap();
        let (source, ready) = if radar.is_some() {
            ("uart", "radar configured")
        } else {
            ("dca1000", "receiving raw frames")
        };
        let run = SystemRun::spawn_with_ipc(
            "run",
            config.to_str().unwrap(),
            &ipc_settings,
            &["--source", source, "--json", "--model", ""],
        );
        let listening = run.wait_for(Duration::from_secs(30), |run| run.log().contains(ready));
        assert!(listening, "the radar reader never listened:\n{}", run.log());
        Self {
            _dir: dir,
            prefix,
            target,
            imu,
            radar,
            run,
            misses,
            reports,
            ipc,
            gaps: 0,
        }
    }

    /// A board streaming `frames` frames to the radar reader, losing the
    /// packets `drop_sequences`.
    fn board(&self, frames: usize, drop_sequences: BTreeSet<u32>) -> Dca1000Emulator {
        Dca1000Emulator::start(
            adc_stream(frames),
            Dca1000Options {
                target: self.target,
                frame_bytes: frame_bytes(),
                frame_period: FRAME_PERIOD,
                payload_bytes: DEFAULT_PAYLOAD_BYTES,
                drop_sequences,
                swap_after_sequences: BTreeSet::new(),
            },
        )
        .unwrap()
    }

    fn events(&self) -> Vec<Value> {
        self.run.events()
    }

    fn frames(&self) -> Vec<u64> {
        self.events()
            .iter()
            .map(|event| event["frame"].as_u64().unwrap())
            .collect()
    }

    fn last_frame(&self) -> u64 {
        self.frames().last().copied().unwrap_or(0)
    }

    /// Counts the sequence-gap misses the monitor published so far.
    fn take_gaps(&mut self) -> u64 {
        while let Some(miss) = self.misses.receive().unwrap() {
            if miss.kind == MissKind::SequenceGap as u32 {
                self.gaps += 1;
            }
        }
        self.gaps
    }

    /// Waits up to 5 s for more than `count` sequence-gap misses.
    fn wait_gaps_above(&mut self, count: u64) -> bool {
        let deadline = Instant::now() + Duration::from_secs(5);
        while self.take_gaps() <= count && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        self.take_gaps() > count
    }

    /// Waits until `count` events with a frame index above `after` arrived.
    fn wait_events_after(&self, after: u64, count: usize, what: &str) {
        let arrived = self.run.wait_for(Duration::from_secs(30), |run| {
            run.events()
                .iter()
                .filter(|event| event["frame"].as_u64().unwrap() > after)
                .count()
                >= count
        });
        assert!(
            arrived,
            "{what}: no {count} events after frame {after}; frames {:?}\n{}",
            self.frames(),
            self.run.log()
        );
    }

    /// Stops the run (SIGTERM); checks the exit and that nothing is left.
    fn stop(mut self) -> String {
        assert_eq!(self.run.terminate(), Some(0), "{}", self.run.log());
        let log = self.run.log();
        let prefix = self.prefix.clone();
        drop(self.misses);
        drop(self.reports);
        drop(self.ipc);
        assert_nothing_left(&prefix);
        log
    }
}

/// A sensor-fault event names its cause: an incomplete radar frame or an
/// IMU fault (on this shared 2-core machine the IMU's samples are now and
/// then more than `imu_timeout_ms` late; such frames are flagged, as they
/// must be).
fn radar_intact_or_explained(event: &Value) -> bool {
    event["status"] != "sensor_fault"
        || event["radar_missing_bytes"] != 0
        || !event["imu_fault"].is_null()
}

fn strictly_increasing(frames: &[u64]) -> bool {
    frames.windows(2).all(|pair| pair[1] > pair[0])
}

#[test]
fn a_pulled_cable_and_a_restarted_board_are_gaps_after_which_frames_resume() {
    let mut system = LiveSystem::start("dca-gap");
    let board = system.board(120, BTreeSet::new());
    system.wait_events_after(0, 8, "start");
    board.set_cable_pulled(true);
    let pulled_after = system.last_frame();
    std::thread::sleep(Duration::from_millis(1000));
    board.set_cable_pulled(false);
    system.wait_events_after(pulled_after + 5, 5, "after the cable came back");
    let frames = system.frames();
    assert!(
        strictly_increasing(&frames),
        "indices went back: {frames:?}"
    );
    let gap = frames
        .windows(2)
        .map(|pair| pair[1] - pair[0])
        .max()
        .unwrap();
    assert!(
        gap >= 5,
        "1 s without packets left a gap of {gap}: {frames:?}"
    );
    assert!(system.wait_gaps_above(0), "the monitor reported no gap");
    // The board is power-cycled: a new stream from byte count 0.
    drop(board);
    let before_restart = system.last_frame();
    std::thread::sleep(Duration::from_millis(500));
    let _board = system.board(60, BTreeSet::new());
    system.wait_events_after(before_restart, 8, "after the board restarted");
    let frames = system.frames();
    assert!(
        strictly_increasing(&frames),
        "indices went back: {frames:?}"
    );
    let events = system.events();
    assert!(
        events.iter().all(radar_intact_or_explained),
        "a fault without a cause: {events:?}"
    );
    let log = system.stop();
    assert!(log.contains("no radar frame within the deadline"), "{log}");
    assert!(log.contains("DCA1000 stream faults"), "{log}");
    let reader = summary(&log, "frames_published");
    assert_eq!(reader["udp_stream_restarts"], 1, "{reader}");
    assert!(
        reader["udp_frames_without_data"].as_u64().unwrap() >= 5,
        "{reader}"
    );
    assert_eq!(reader["reconnects"], 0, "{reader}");
}

/// A simulated IWR1642 (SDK 3.x frames of three points, one per
/// configured frame period) with its ports in a new directory.
fn uart_radar() -> (tempfile::TempDir, Iwr1642Emulator) {
    let dir = tempfile::tempdir().unwrap();
    let frames = Box::new(|n: u32| {
        let points: Vec<DetectedPoint> = (0..3)
            .map(|i| DetectedPoint {
                x_m: 0.1 * i as f32,
                y_m: 1.5 + 0.2 * i as f32,
                ..DetectedPoint::default()
            })
            .collect();
        let mut bytes = Vec::new();
        let frame = EncodeFrame {
            frame_number: n,
            points: &points,
            ..EncodeFrame::new(SdkVersion::from_word(0x0306_0000))
        };
        encode_frame(&frame, &mut bytes).expect("encodable frame");
        bytes
    });
    let device = Iwr1642Emulator::start(
        &dir.path().join("cli"),
        &dir.path().join("data"),
        Iwr1642Options {
            reject_command: None,
            replies: CliReplies::Prompt,
            frame_period: FRAME_PERIOD,
            data_baud: 921_600,
            frames,
        },
    )
    .unwrap();
    (dir, device)
}

/// Kills the one child of `run` whose /proc comm is `comm` with SIGKILL
/// and waits until the supervisor started a new one.
fn kill_and_wait_for_restart(run: &SystemRun, comm: &str) {
    let pids = child_pids(run.pid(), comm);
    assert_eq!(pids.len(), 1, "{comm}: {pids:?}");
    // SAFETY: kill(2) on a child of the run this test started.
    assert_eq!(
        unsafe { libc::kill(pids[0] as libc::pid_t, libc::SIGKILL) },
        0
    );
    let restarted = run.wait_for(Duration::from_secs(20), |run| {
        let again = child_pids(run.pid(), comm);
        again.len() == 1 && again[0] != pids[0]
    });
    assert!(restarted, "{comm} was not restarted:\n{}", run.log());
}

/// The events' `t_s`.
fn times(events: &[Value]) -> Vec<f64> {
    events
        .iter()
        .map(|event| event["t_s"].as_f64().unwrap())
        .collect()
}

#[test]
fn a_killed_uart_radar_reader_continues_with_forward_indices() {
    let (dir, device) = uart_radar();
    let mut system =
        LiveSystem::start_with("uart-kill", Some((dir, device)), Transport::SharedMemory);
    system.wait_events_after(0, 5, "start");
    let killed_after = system.last_frame();
    kill_and_wait_for_restart(&system.run, "dimrad-radar-re");
    // The device numbers its frames from 1 again after the new reader's
    // sensorStart; the system's indices go on after the last event.
    system.wait_events_after(killed_after, 5, "after the restart");
    let frames = system.frames();
    assert!(
        strictly_increasing(&frames),
        "indices went back: {frames:?}"
    );
    assert!(
        frames.windows(2).any(|pair| pair[1] >= pair[0] + 2),
        "the restart left no gap: {frames:?}"
    );
    assert!(system.wait_gaps_above(0), "the monitor reported no gap");
    let times = times(&system.events());
    assert!(
        times.windows(2).all(|pair| pair[1] > pair[0]),
        "t_s went back: {times:?}"
    );
    assert_eq!(system.radar.as_ref().unwrap().sensor_starts(), 2);
    system.stop();
}

#[test]
fn a_killed_simulated_radar_reader_continues_at_the_frame_due_now() {
    let prefix = unique_prefix("sim-kill");
    let mut run = SystemRun::start(&prefix, &["--source", "sim", "--json", "--model", ""]);
    let frames = |run: &SystemRun| -> Vec<u64> {
        run.events()
            .iter()
            .map(|event| event["frame"].as_u64().unwrap())
            .collect()
    };
    assert!(
        run.wait_for(Duration::from_secs(30), |run| run.events().len() >= 10),
        "{}",
        run.log()
    );
    let killed_after = frames(&run).last().copied().unwrap();
    let killed_at = std::time::Instant::now();
    kill_and_wait_for_restart(&run, "dimrad-radar-re");
    assert!(
        run.wait_for(Duration::from_secs(30), |run| {
            frames(run).iter().filter(|&&f| f > killed_after).count() >= 5
        }),
        "no events after the restart: {:?}\n{}",
        frames(&run),
        run.log()
    );
    let events = run.events();
    let frames = frames(&run);
    assert!(
        strictly_increasing(&frames),
        "indices went back or repeated: {frames:?}"
    );
    let times = times(&events);
    assert!(
        times.windows(2).all(|pair| pair[1] > pair[0]),
        "t_s went back: {times:?}"
    );
    // The first frame after the restart is the one due then, not the one
    // after the last event: the frames of the outage are a gap.
    let first_after = frames.iter().copied().find(|&f| f > killed_after).unwrap();
    let outage_frames = (killed_at.elapsed().as_secs_f64() / 0.1) as u64;
    assert!(
        first_after > killed_after + 1 && first_after <= killed_after + outage_frames + 2,
        "{killed_after} then {first_after}: {frames:?}"
    );
    assert_eq!(run.terminate(), Some(0), "{}", run.log());
    assert_nothing_left(&prefix);
}

/// `dimrad sim recording` of one simulated approach into `dir`; returns the
/// recording's frame count.
fn sim_recording(dir: &std::path::Path) -> u64 {
    let sim = dimrad_system_tests::dimrad(&[
        "sim",
        "recording",
        "--out",
        dir.to_str().unwrap(),
        "--depth-cm",
        "30",
        "--height-cm",
        "16",
        "--seed",
        "5",
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let adc = std::fs::metadata(dir.join("adc_data.bin")).unwrap().len();
    adc / frame_bytes() as u64
}

#[test]
fn a_replay_reader_killed_after_its_last_frame_does_not_replay_again() {
    let dir = tempfile::tempdir().unwrap();
    let frame_count = sim_recording(dir.path());
    let prefix = unique_prefix("replay-kill");
    let recording = dir.path().to_str().unwrap();
    let mut run = SystemRun::start(
        &prefix,
        &[
            "--source",
            "replay",
            "--recording",
            recording,
            "--json",
            "--model",
            "",
        ],
    );
    let last = frame_count - 1;
    assert!(
        run.wait_for(Duration::from_secs(60), |run| run
            .events()
            .iter()
            .any(|event| event["frame"] == last)),
        "{}",
        run.log()
    );
    // The reader lingers after its last frame: killed then, its restart
    // must not start the recording over.
    kill_and_wait_for_restart(&run, "dimrad-radar-re");
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    let frames: Vec<u64> = run
        .events()
        .iter()
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    assert!(strictly_increasing(&frames), "{frames:?}");
    assert_eq!(frames.len() as u64, frame_count, "{frames:?}");
    assert_nothing_left(&prefix);
}

#[test]
fn a_damaged_imu_csv_in_a_replay_ends_that_stream_once_instead_of_a_crash_loop() {
    let dir = tempfile::tempdir().unwrap();
    let frame_count = sim_recording(dir.path());
    // `head -c 19990`: the file cut off mid-line.
    let csv = dir.path().join("imu.csv");
    let text = std::fs::read(&csv).unwrap();
    std::fs::write(&csv, &text[..text.len() * 3 / 5]).unwrap();
    let prefix = unique_prefix("bad-csv");
    let mut run = SystemRun::start(
        &prefix,
        &[
            "--source",
            "replay",
            "--recording",
            dir.path().to_str().unwrap(),
            "--json",
            "--model",
            "",
        ],
    );
    let code = run.wait_exit(Duration::from_secs(90));
    let log = run.log();
    assert_eq!(code, Some(1), "{log}");
    assert!(
        log.contains("dimrad-imu-reader ended its stream on bad input"),
        "{log}"
    );
    assert_eq!(log.matches("the IMU stream ends here").count(), 1, "{log}");
    assert!(!log.contains("process died"), "a restart: {log}");
    let frames: Vec<u64> = run
        .events()
        .iter()
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    assert!(
        !frames.is_empty() && strictly_increasing(&frames),
        "{frames:?}"
    );
    assert!(
        frames.iter().all(|&frame| frame < frame_count),
        "{frames:?}"
    );
    assert_nothing_left(&prefix);
}

#[test]
fn an_unplugged_uart_radar_is_a_gap_after_which_frames_resume() {
    let (dir, device) = uart_radar();
    let mut system =
        LiveSystem::start_with("uart-unplug", Some((dir, device)), Transport::SharedMemory);
    system.wait_events_after(0, 5, "start");
    let radar = system.radar.as_ref().unwrap();
    radar.unplug();
    let unplugged_after = system.last_frame();
    std::thread::sleep(Duration::from_millis(800));
    radar.replug().unwrap();
    system.wait_events_after(unplugged_after, 5, "after the radar came back");
    let frames = system.frames();
    assert!(
        strictly_increasing(&frames),
        "indices went back: {frames:?}"
    );
    assert!(
        frames.windows(2).any(|pair| pair[1] >= pair[0] + 4),
        "0.8 s without the radar left no gap: {frames:?}"
    );
    assert!(system.wait_gaps_above(0), "the monitor reported no gap");
    let events = system.events();
    assert!(
        events.iter().all(radar_intact_or_explained),
        "a fault without a cause: {events:?}"
    );
    assert_eq!(system.radar.as_ref().unwrap().sensor_starts(), 2);
    let log = system.stop();
    assert!(log.contains("radar lost"), "{log}");
    assert!(
        !log.contains("process died"),
        "nothing had to be restarted: {log}"
    );
    let reader = summary(&log, "frames_published");
    assert_eq!(reader["reconnects"], 1, "{reader}");
    assert_eq!(reader["uart_frames_lost"], 0, "{reader}");
}

#[test]
fn a_burst_of_lost_packets_flags_its_frames_and_later_frames_are_intact() {
    let mut system = LiveSystem::start("dca-burst");
    let packets_per_frame = frame_bytes().div_ceil(DEFAULT_PAYLOAD_BYTES) as u32;
    // 60 consecutive packets from the sixth packet of frame 10 on: the end
    // of frame 10, all of frame 11 and the start of frame 12.
    let first = 10 * packets_per_frame + 6;
    let burst: BTreeSet<u32> = (first..first + 60).collect();
    let frames = 30;
    let board = system.board(frames, burst);
    system.wait_events_after(20, 9, "after the burst");
    while (board.frames_sent() as usize) < frames {
        std::thread::sleep(Duration::from_millis(20));
    }
    // The last frame is finished by the reader's idle flush.
    system.wait_events_after(28, 1, "the last frame");
    let events = system.events();
    let by_frame = |frame: u64| events.iter().find(|e| e["frame"] == frame);
    // Frame 10 is finished (incomplete) when frame 13's packets arrive,
    // before any newer frame was published: it is published, flagged.
    let event = by_frame(10).expect("an event for frame 10");
    assert_eq!(event["status"], "sensor_fault", "{event}");
    assert!(
        event["radar_missing_bytes"].as_u64().unwrap() > 0,
        "{event}"
    );
    assert!(event["initial"].is_null(), "{event}");
    // Frame 11 received nothing; frame 12 is finished only after frame 13
    // was published whole: neither is published, both are counted.
    assert!(by_frame(11).is_none(), "frame 11 received nothing");
    assert!(by_frame(12).is_none(), "frame 12 would be out of order");
    assert!(
        strictly_increasing(&system.frames()),
        "{:?}",
        system.frames()
    );
    for frame in (0..10).chain(13..30) {
        let event = by_frame(frame).unwrap_or_else(|| panic!("no event for frame {frame}"));
        assert_eq!(event["radar_missing_bytes"], 0, "{event}");
        assert!(radar_intact_or_explained(event), "{event}");
    }
    assert!(
        system.wait_gaps_above(0),
        "the monitor reported no gap for frame 11"
    );
    let log = system.stop();
    let reader = summary(&log, "frames_published");
    assert_eq!(reader["udp_packets_lost"], 60, "{reader}");
    assert_eq!(reader["frames_incomplete"], 2, "{reader}");
    assert_eq!(reader["udp_frames_without_data"], 1, "{reader}");
    assert_eq!(reader["frames_out_of_order"], 1, "{reader}");
    let worker = summary(&log, "frames_processed");
    assert!(worker["sensor_faults"].as_u64().unwrap() >= 1, "{worker}");
}

#[test]
fn a_stalled_imu_flags_events_as_sensor_faults_and_estimates_resume() {
    let system = LiveSystem::start("imu-stall");
    let _board = system.board(100, BTreeSet::new());
    let with_gamma = |system: &LiveSystem| {
        system
            .events()
            .iter()
            .filter(|event| !event["gamma_deg"].is_null())
            .count()
    };
    assert!(
        system
            .run
            .wait_for(Duration::from_secs(30), |_| with_gamma(&system) >= 8),
        "no γ:\n{}",
        system.run.log()
    );
    system.imu.set_silent(true);
    let stalled_after = system.last_frame();
    std::thread::sleep(Duration::from_millis(1500));
    system.imu.set_silent(false);
    let resumed_after = system.last_frame();
    let resumed = system.run.wait_for(Duration::from_secs(30), |system_run| {
        system_run
            .events()
            .iter()
            .filter(|e| e["frame"].as_u64().unwrap() > resumed_after && !e["gamma_deg"].is_null())
            .count()
            >= 8
    });
    assert!(resumed, "γ did not come back:\n{}", system.run.log());
    let events = system.events();
    let stalled: Vec<&Value> = events
        .iter()
        .filter(|e| {
            let frame = e["frame"].as_u64().unwrap();
            frame > stalled_after + 1 && frame < resumed_after
        })
        .collect();
    assert!(
        stalled.len() >= 8,
        "{} frames during the stall",
        stalled.len()
    );
    for event in &stalled {
        assert_eq!(event["status"], "sensor_fault", "{event}");
        assert_eq!(event["imu_fault"], "stale", "{event}");
        assert!(event["gamma_deg"].is_null(), "a stale γ: {event}");
        assert!(event["radar_height_cm"].is_null(), "{event}");
    }
    // The silence costs one frame the IMU timeout (50 ms); every later frame
    // of it runs on arrival, on time, none is dropped.
    let frames: Vec<u64> = stalled
        .iter()
        .map(|e| e["frame"].as_u64().unwrap())
        .collect();
    assert!(
        frames.windows(2).all(|pair| pair[1] == pair[0] + 1),
        "frames lost during the stall: {frames:?}"
    );
    let held: Vec<f64> = stalled
        .iter()
        .map(|e| e["latency"]["dsp_us"].as_f64().unwrap())
        .collect();
    let waited = held.iter().filter(|&&dsp_us| dsp_us >= 25_000.0).count();
    assert!(
        waited <= 1,
        "frames of a silent IMU were held (dsp µs): {held:?}"
    );
    // Never a γ on a faulted frame, never a fault with a γ.
    for event in &events {
        assert_eq!(
            event["gamma_deg"].is_null(),
            event["status"] == "sensor_fault",
            "{event}"
        );
    }
    let last = events.last().unwrap();
    let gamma = last["gamma_deg"].as_f64().unwrap();
    assert!((gamma + 20.0).abs() < 1.0, "γ after the stall: {gamma}");
    let log = system.stop();
    assert!(log.contains("the IMU is silent"), "{log}");
    assert!(log.contains("the IMU resumed"), "{log}");
    let worker = summary(&log, "frames_processed");
    assert!(worker["sensor_faults"].as_u64().unwrap() >= 8, "{worker}");
}

/// A service of the live system that `kill -9` takes down.
#[derive(Clone, Copy)]
struct KillCase {
    binary: &'static str,
    /// As /proc/PID/comm shows it (15 characters).
    comm: &'static str,
    /// Radar frames are lost while it is down: the monitor reports a
    /// sequence gap.
    loses_frames: bool,
}

/// The radar reader, the IMU reader, the DSP worker, the deadline monitor.
const KILL_CASES: [KillCase; 4] = [
    KillCase {
        binary: "dimrad-radar-reader",
        comm: "dimrad-radar-re",
        loses_frames: true,
    },
    KillCase {
        binary: "dimrad-imu-reader",
        comm: "dimrad-imu-read",
        loses_frames: false,
    },
    KillCase {
        binary: "dimrad-dsp-worker",
        comm: "dimrad-dsp-work",
        loses_frames: true,
    },
    KillCase {
        binary: "dimrad-deadline-monitor",
        comm: "dimrad-deadline",
        loses_frames: false,
    },
];

#[test]
fn every_service_killed_with_sigkill_is_restarted_and_events_resume() {
    kill_each_in_turn("kill", Transport::SharedMemory, &KILL_CASES);
}

#[test]
fn over_unix_sockets_a_killed_reader_and_worker_are_restarted_and_events_resume() {
    // A killed process's socket names vanish with it: the restarted one
    // binds them again, and the others send to it without being told.
    kill_each_in_turn(
        "kill-sock",
        Transport::UnixSocket,
        &[KILL_CASES[0], KILL_CASES[2]],
    );
}

/// Runs the live system on `transport` and kills each of `cases` in turn:
/// each is restarted once, events resume, frames stay in order.
fn kill_each_in_turn(name: &str, transport: Transport, cases: &[KillCase]) {
    let mut system = LiveSystem::start_with(name, None, transport);
    let _board = system.board(400, BTreeSet::new());
    system.wait_events_after(0, 5, "start");
    for case in cases {
        let pids = child_pids(system.run.pid(), case.comm);
        assert_eq!(pids.len(), 1, "{}: {pids:?}", case.binary);
        let gaps_before = system.take_gaps();
        let killed_after = system.last_frame();
        let deaths = |log: &str| {
            log.lines()
                .filter(|line| {
                    line.contains("process died; restarting") && line.contains(case.binary)
                })
                .count()
        };
        let deaths_before = deaths(&system.run.log());
        // SAFETY: kill(2) on a child of the run this test started.
        assert_eq!(
            unsafe { libc::kill(pids[0] as libc::pid_t, libc::SIGKILL) },
            0
        );
        let restarted = system.run.wait_for(Duration::from_secs(20), |run| {
            let again = child_pids(run.pid(), case.comm);
            again.len() == 1 && again[0] != pids[0]
        });
        assert!(
            restarted,
            "{} was not restarted:\n{}",
            case.binary,
            system.run.log()
        );
        system.wait_events_after(killed_after + 3, 5, case.binary);
        assert_eq!(
            deaths(&system.run.log()),
            deaths_before + 1,
            "{}: the supervisor reported the death once",
            case.binary
        );
        if case.loses_frames {
            assert!(
                system.wait_gaps_above(gaps_before),
                "{}: the monitor reported no gap",
                case.binary
            );
        }
        if case.binary == "dimrad-deadline-monitor" {
            // The restarted monitor reports again.
            while system.reports.receive().unwrap().is_some() {}
            let deadline = Instant::now() + Duration::from_secs(10);
            let mut reported = false;
            while !reported && Instant::now() < deadline {
                reported = system.reports.receive().unwrap().is_some();
                std::thread::sleep(Duration::from_millis(20));
            }
            assert!(reported, "the restarted monitor published no report");
        }
    }
    let frames = system.frames();
    assert!(strictly_increasing(&frames), "{frames:?}");
    let log = system.stop();
    for case in cases {
        assert!(
            log.contains(&format!("{} ×1", case.binary)),
            "restarts: {log}"
        );
    }
}

#[test]
fn an_incompatible_service_is_reported_and_once_its_holder_died_cleaned_at_start_up() {
    // An iceoryx2 namespace of its own: iceoryx2 cleans dead nodes whenever
    // a node is created (config/iceoryx2.toml), so in the shared namespace
    // a parallel test could clean up after the killed holder first.
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(repo_path("config/iceoryx2.toml")).unwrap();
    let own_prefix = format!("dimrad_squat_{}_", std::process::id());
    let config = shipped.replace(
        "prefix = \"dimrad_\"",
        &format!("prefix = \"{own_prefix}\""),
    );
    assert_ne!(
        config, shipped,
        "the shipped iceoryx2.toml sets global.prefix"
    );
    let iceoryx2_config = dir.path().join("iceoryx2.toml");
    std::fs::write(&iceoryx2_config, config).unwrap();
    let prefix = unique_prefix("squat");
    let ipc = dimrad_ipc::IpcSettings {
        iceoryx2_config,
        service_prefix: prefix.clone(),
        transport: dimrad_ipc::Transport::SharedMemory,
    };
    /// Killed and reaped on drop, even when the test fails.
    struct Squatter(std::process::Child);
    impl Drop for Squatter {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut squatter = Squatter(
        Command::new(env!("CARGO_BIN_EXE_dimrad-test-squatter"))
            .arg(&ipc.iceoryx2_config)
            .arg(&prefix)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut ready = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(squatter.0.stdout.take().unwrap()),
        &mut ready,
    )
    .unwrap();
    assert_eq!(ready.trim(), "ready");
    let args = ["--json", "--model", "", "--duration-s", "3"];
    let settings = repo_path("config/dimrad.toml");
    // Held by a live process: a clear error, nothing started.
    let mut refused = SystemRun::spawn_with_ipc("run", &settings, &ipc, &args);
    assert_eq!(refused.wait_exit(Duration::from_secs(30)), Some(1));
    let log = refused.log();
    assert!(
        log.contains(&format!("{prefix}/stairs/events"))
            && log.contains("exists with another payload type or size"),
        "{log}"
    );
    assert!(refused.events().is_empty());
    // Left by a process killed with SIGKILL: cleaned at start-up.
    drop(squatter);
    let mut run = SystemRun::spawn_with_ipc("run", &settings, &ipc, &args);
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    let log = run.log();
    assert!(log.contains("dead node(s) of earlier processes"), "{log}");
    assert!(run.events().len() >= 5, "{log}");
    let left = dimrad_ipc::housekeeping::services_of(&ipc).unwrap();
    assert!(left.is_empty(), "services left after the run: {left:?}");
}
