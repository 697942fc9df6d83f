//! The monitor against synthetic events on real iceoryx2 services: the
//! budget of the frame's gait phase, gaps, silence and the report.

use core::time::Duration;
use std::time::Instant;

use deadline_monitor::{run, DeadlineMonitorSettings, MonitorOptions, PhaseBudget};
use dimrad_ipc::events::{DeadlineMiss, DeadlineReport, MissKind, StairEvent, END_TO_END};
use dimrad_ipc::payload::{GAIT_STANCE, GAIT_SWING};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::{Ipc, IpcSettings};
use dimrad_runtime::runtime::Shutdown;

fn settings() -> IpcSettings {
    IpcSettings::isolated("monitor-test")
}

#[test]
fn misses_follow_the_phase_budget_gaps_and_silence() {
    let ipc_settings = settings();
    let ipc = Ipc::open(&ipc_settings, "monitor-test").unwrap();
    let misses = ipc.subscriber::<DeadlineMiss>().unwrap();
    let reports = ipc.subscriber::<DeadlineReport>().unwrap();
    let mut events = ipc.publisher::<StairEvent>(Stage::EventPublish).unwrap();
    let shutdown = Shutdown::new();
    let monitor = {
        let options = MonitorOptions {
            ipc: ipc_settings.clone(),
            shutdown: shutdown.clone(),
        };
        // Only the stance end-to-end budget can trip: a loaded machine
        // delays the monitor's wake-ups, and that must not add misses.
        let generous = PhaseBudget {
            reader_ms: 10_000.0,
            transport_ms: 10_000.0,
            dsp_ms: 10_000.0,
            publish_ms: 10_000.0,
            delivery_ms: 10_000.0,
            end_to_end_ms: 10_000.0,
        };
        let settings = DeadlineMonitorSettings {
            report_interval_ms: 200,
            stance: PhaseBudget {
                end_to_end_ms: PhaseBudget::STANCE.end_to_end_ms,
                ..generous
            },
            swing: generous,
            ..DeadlineMonitorSettings::default()
        };
        std::thread::spawn(move || run(&settings, &options))
    };
    let deadline = Instant::now() + Duration::from_secs(10);
    while ipc.connections::<StairEvent>().unwrap().subscribers == 0 {
        assert!(Instant::now() < deadline, "the monitor never subscribed");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Frames acquired 60 ms ago: over the stance budget (45 ms), within
    // the (here generous) swing budget; frame 3 is missing.
    for (frame, phase) in [
        (0, GAIT_SWING),
        (1, GAIT_STANCE),
        (2, GAIT_SWING),
        (4, GAIT_SWING),
    ] {
        events
            .publish(|event| {
                let header = event.header;
                *event = StairEvent {
                    header,
                    gait_phase: phase,
                    frame_period_ns: 100_000_000,
                    ..StairEvent::EMPTY
                };
                event.header.frame_index = frame;
                let now = monotonic_ns();
                event
                    .header
                    .trace
                    .stamp(Stage::AcquisitionComplete, now - 60_000_000);
                event
                    .header
                    .trace
                    .stamp(Stage::ReaderPublish, now - 59_000_000);
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    // Then silence: more than 1.5 frame periods. The misses are read while
    // the monitor runs (a departed publisher's samples are dropped).
    let mut kinds = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while kinds.len() < 3 && Instant::now() < deadline {
        misses.wait(Duration::from_millis(50)).unwrap();
        while let Some(miss) = misses.receive().unwrap() {
            kinds.push((
                MissKind::from_code(miss.kind).unwrap(),
                miss.header.frame_index,
            ));
            if miss.kind == MissKind::OverBudget as u32 {
                assert_eq!(miss.stage, END_TO_END);
                assert_eq!(miss.budget_ns, 45_000_000);
            }
            if miss.kind == MissKind::SequenceGap as u32 {
                assert_eq!(miss.frames_missing, 1);
            }
        }
    }
    let mut last_report = None;
    let deadline = Instant::now() + Duration::from_secs(5);
    while last_report.is_none_or(|r: DeadlineReport| r.misses_silent == 0)
        && Instant::now() < deadline
    {
        reports.wait(Duration::from_millis(50)).unwrap();
        while let Some(report) = reports.receive().unwrap() {
            last_report = Some(*report);
        }
    }
    shutdown.request();
    let summary = monitor.join().unwrap().unwrap();
    assert_eq!(
        kinds,
        [
            (MissKind::OverBudget, 1),
            (MissKind::SequenceGap, 3),
            (MissKind::SilentProducer, 4),
        ]
    );
    assert_eq!(summary.frames_seen, 4);
    assert_eq!(summary.frames_dropped, 1);
    let report = last_report.expect("a report");
    assert_eq!(report.frames_seen, 4);
    assert_eq!(report.misses_silent, 1);
}
