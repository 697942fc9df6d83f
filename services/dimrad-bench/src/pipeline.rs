//! One run of the real multi-process pipeline on the simulated sensors:
//! the supervisor of `dimrad run` starts the four services, this process
//! is the consumer and records every event's latency trace.

use std::time::{Duration, Instant};

use dimrad_client::StairEvents;
use dimrad_ipc::events::{DeadlineMiss, MissKind, StairEvent, END_TO_END};
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::Ipc;
use dimrad_runtime::runtime::Shutdown;
use serde::Serialize;

use crate::peer::PeerLauncher;
use crate::reference::{PacedHops, PacedReferences, ReceiverWait};
use crate::stall_probe::{MachineStalls, MissSpan, Span, StallProbe};
use dimrad::system::IpcArgs;
use dimrad_runtime::latency::LatencyHistogram;
use dimrad_supervisor::{
    check_settings, clean_up_after_crashes, open_after_cleanup, start_system, RunTuning, Source,
    StartedSystem, SystemSource,
};

/// The measured quantities of the trace, with their table and JSON names:
/// the five hops and end to end (frame complete → event at this consumer).
pub const QUANTITIES: [(&str, Stage, Stage); 6] = [
    ("reader", Stage::AcquisitionComplete, Stage::ReaderPublish),
    ("transport", Stage::ReaderPublish, Stage::WorkerReceive),
    ("dsp", Stage::WorkerReceive, Stage::DspDone),
    ("publish", Stage::DspDone, Stage::EventPublish),
    ("delivery", Stage::EventPublish, Stage::ConsumerReceive),
    (
        "end_to_end",
        Stage::AcquisitionComplete,
        Stage::ConsumerReceive,
    ),
];

/// Index of the end-to-end latency in [`QUANTITIES`].
pub const END_TO_END_INDEX: usize = 5;

/// Deadline misses the monitor published during a run, by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MissCounts {
    /// A hop or the chain over its budget.
    pub over_budget: u64,
    /// Radar frames missing between two events.
    pub sequence_gap: u64,
    /// No event within 1.5 frame periods.
    pub silent_producer: u64,
}

/// What one pipeline run measured.
#[derive(Debug, Clone)]
pub struct PipelineMeasurement {
    /// One histogram per entry of [`QUANTITIES`].
    pub latency: Vec<LatencyHistogram>,
    /// Transport + publish + delivery of each frame (the pipeline's IPC).
    pub ipc_latency: LatencyHistogram,
    /// Frames the radar reader was asked for.
    pub frames_requested: u64,
    /// Events received.
    pub events_received: u64,
    /// Reader sequence of the first frame that never became an event here.
    pub first_lost_frame: Option<u64>,
    /// Acquisition stamps of the first and the last event, ns.
    pub first_acquisition_ns: u64,
    /// See `first_acquisition_ns`.
    pub last_acquisition_ns: u64,
    /// Acquisition stamp of the last event before the first loss, ns.
    pub last_before_loss_ns: u64,
    /// Events before the first loss.
    pub events_before_loss: u64,
    /// Events this consumer missed itself (it read too slowly).
    pub events_lost_by_consumer: u64,
    /// The deadline monitor's misses.
    pub misses: MissCounts,
    /// The DSP worker's CPU time over the wall time from the first event
    /// to the last, percent of one core (None: not readable).
    pub worker_cpu_percent: Option<f64>,
    /// The reference hops paced like this run, measured during it.
    pub paced: Option<PacedHops>,
    /// The over-budget misses and silences, as spans of time.
    pub miss_spans: Vec<MissSpan>,
    /// The machine's stalls during the run (None: no probe).
    pub machine: Option<MachineStalls>,
    /// When this consumer received the last event (CLOCK_MONOTONIC ns).
    last_received_ns: Option<u64>,
    /// The radar's frame period as the last event gave it, ns.
    frame_period_ns: u64,
}

impl PipelineMeasurement {
    fn new(frames: u64) -> Self {
        Self {
            latency: QUANTITIES.iter().map(|_| LatencyHistogram::new()).collect(),
            ipc_latency: LatencyHistogram::new(),
            frames_requested: frames,
            events_received: 0,
            first_lost_frame: None,
            first_acquisition_ns: 0,
            last_acquisition_ns: 0,
            last_before_loss_ns: 0,
            events_before_loss: 0,
            events_lost_by_consumer: 0,
            misses: MissCounts::default(),
            worker_cpu_percent: None,
            paced: None,
            // Room for one miss per frame, so that the consumer loop
            // does not allocate while it measures (more are still kept).
            miss_spans: Vec::with_capacity(frames as usize),
            machine: None,
            last_received_ns: None,
            frame_period_ns: 0,
        }
    }

    fn record(&mut self, event: &StairEvent, expected_sequence: u64) {
        let trace = &event.header.trace;
        for (histogram, (_, from, to)) in self.latency.iter_mut().zip(QUANTITIES) {
            if let Some(latency_ns) = trace.between_ns(from, to) {
                histogram.record_ns(latency_ns);
            }
        }
        let ipc_hops = [
            trace.between_ns(Stage::ReaderPublish, Stage::WorkerReceive),
            trace.between_ns(Stage::DspDone, Stage::EventPublish),
            trace.between_ns(Stage::EventPublish, Stage::ConsumerReceive),
        ];
        if let [Some(transport), Some(publish), Some(delivery)] = ipc_hops {
            self.ipc_latency.record_ns(transport + publish + delivery);
        }
        let acquired_ns = trace.get_ns(Stage::AcquisitionComplete).unwrap_or(0);
        if self.events_received == 0 {
            self.first_acquisition_ns = acquired_ns;
        }
        self.last_acquisition_ns = acquired_ns;
        if self.first_lost_frame.is_none() && event.radar_sequence != expected_sequence {
            self.first_lost_frame = Some(expected_sequence);
        }
        if self.first_lost_frame.is_none() {
            self.events_before_loss += 1;
            self.last_before_loss_ns = acquired_ns;
        }
        self.events_received += 1;
        self.last_received_ns = trace.get_ns(Stage::ConsumerReceive);
        self.frame_period_ns = event.frame_period_ns;
    }

    fn count_miss(&mut self, miss: &DeadlineMiss) {
        // The silence after the last frame is the end of the run.
        let after_the_run = self
            .last_received_ns
            .is_some_and(|at| miss.header.t_ns > at)
            && self.events_received >= self.frames_requested;
        match MissKind::from_code(miss.kind) {
            Some(MissKind::SilentProducer) if after_the_run => {}
            Some(MissKind::OverBudget) => {
                self.misses.over_budget += 1;
                self.miss_spans.push(late_hop_span(miss));
            }
            Some(MissKind::SequenceGap) => self.misses.sequence_gap += 1,
            Some(MissKind::SilentProducer) => {
                self.misses.silent_producer += 1;
                self.miss_spans
                    .push(silence_span(miss, self.frame_period_ns));
            }
            None => {}
        }
    }

    /// Frames that never became an event at this consumer.
    pub fn frames_lost(&self) -> u64 {
        self.frames_requested.saturating_sub(self.events_received)
    }

    /// Frames per second over the whole run (by acquisition stamps).
    pub fn frame_rate_hz(&self) -> f64 {
        rate_hz(
            self.events_received,
            self.last_acquisition_ns - self.first_acquisition_ns,
        )
    }

    /// Frames per second before the first lost frame.
    pub fn rate_before_first_loss_hz(&self) -> f64 {
        rate_hz(
            self.events_before_loss,
            self.last_before_loss_ns - self.first_acquisition_ns,
        )
    }
}

/// An over-budget miss as a span: the late hop, ending at the trace's
/// stamp of the stage that ended it (end to end: the monitor's receive),
/// against the hop's budget.
fn late_hop_span(miss: &DeadlineMiss) -> MissSpan {
    let end_stage = if miss.stage == END_TO_END {
        Some(Stage::ConsumerReceive)
    } else {
        Stage::ALL
            .into_iter()
            .find(|&stage| stage as u32 == miss.stage)
    };
    let end_ns = end_stage
        .and_then(|stage| miss.header.trace.get_ns(stage))
        .unwrap_or(miss.header.t_ns);
    MissSpan {
        span: Span::ending_at(end_ns, miss.latency_ns),
        budget_ns: miss.budget_ns,
    }
}

/// A silence as a span: from the last event to when the monitor noticed,
/// against one frame period (the usual gap between events; the monitor's
/// limit of 1.5 periods is only when it speaks up). Without a period seen
/// yet, against the monitor's limit.
fn silence_span(miss: &DeadlineMiss, frame_period_ns: u64) -> MissSpan {
    MissSpan {
        span: Span::ending_at(miss.header.t_ns, miss.latency_ns),
        budget_ns: if frame_period_ns > 0 {
            frame_period_ns
        } else {
            miss.budget_ns
        },
    }
}

fn rate_hz(events: u64, span_ns: u64) -> f64 {
    if events < 2 || span_ns == 0 {
        return 0.0;
    }
    (events - 1) as f64 / (span_ns as f64 * 1e-9)
}

/// How long the bench waits for the next event before it gives up on the
/// rest (a run that stopped producing).
const EVENT_SILENCE: Duration = Duration::from_secs(5);

/// The raw hops to measure during a run, paced like it
/// ([`PacedReferences`]).
#[derive(Debug, Clone)]
pub struct PacedSpec {
    /// The peers of the streams, under a prefix of their own.
    pub peers: PeerLauncher,
    /// The radar's frame period.
    pub period: Duration,
    /// How the worker waits.
    pub worker_wait: ReceiverWait,
}

/// CPU time (user + system) of process `pid` so far, s.
fn process_cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // pid (comm) state ppid ... utime stime: fields 14 and 15.
    let after_comm = &stat[stat.rfind(')')? + 1..];
    let mut fields = after_comm.split_whitespace().skip(11);
    let utime: u64 = fields.next()?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (ticks > 0).then(|| (utime + stime) as f64 / ticks as f64)
}

/// The DSP worker this process started (`/proc/PID/comm` keeps 15 bytes).
fn worker_pid() -> Option<u32> {
    let own = std::process::id().to_string();
    std::fs::read_dir("/proc")
        .ok()?
        .filter_map(Result::ok)
        .filter_map(|entry| entry.file_name().to_str()?.parse::<u32>().ok())
        .find(|pid| {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
                let Some(close) = stat.rfind(')') else {
                    return false;
                };
                let comm = stat[..close].split_once('(').map(|(_, comm)| comm);
                let ppid = stat[close + 1..].split_whitespace().nth(1);
                comm == Some("dimrad-dsp-work") && ppid == Some(own.as_str())
            })
        })
}

/// Runs the system on simulated sensors (`ipc_args`: the bench's own
/// prefix) for
/// `tuning.radar_frames` radar frames and records every event; with
/// `paced`, the raw hops run alongside from the first event on, and with
/// `probe_stalls`, the machine's stall probe.
pub fn measure_pipeline(
    ipc_args: &IpcArgs,
    tuning: &RunTuning,
    paced: Option<&PacedSpec>,
    probe_stalls: bool,
    shutdown: &Shutdown,
) -> anyhow::Result<PipelineMeasurement> {
    let frames = tuning.radar_frames;
    let checked = check_settings(ipc_args.load()?, None)?;
    let settings = checked.ipc(&ipc_args.overrides);
    clean_up_after_crashes(&settings)?;
    let ipc = Ipc::open(&settings, &format!("dimrad-bench-{}", std::process::id()))?;
    let events = open_after_cleanup(&settings, || StairEvents::with_node(&ipc))?;
    let misses = ipc.subscriber::<DeadlineMiss>()?;
    let source = SystemSource {
        source: Source::Sim,
        recording: None,
        pace: true,
        seed: None,
    };
    let StartedSystem { mut supervisor, .. } =
        start_system(&source, &checked, &settings, &ipc, tuning)?;
    let mut measured = PipelineMeasurement::new(frames);
    let mut last_event_at = Instant::now();
    // The first frame comes after the start-up margin of the clock origin.
    let mut silence_limit = EVENT_SILENCE + Duration::from_secs(10);
    let mut references: Option<PacedReferences> = None;
    let mut stall_probe: Option<StallProbe> = None;
    let mut worker_cpu_start: Option<(u32, f64, Instant)> = None;
    let mut result = Ok(());
    while !shutdown.is_requested() {
        match events.receive_timeout(Duration::from_millis(100)) {
            Ok(Some(event)) => {
                measured.record(&event, measured.events_received);
                last_event_at = Instant::now();
                silence_limit = EVENT_SILENCE;
                if measured.events_received == 1 {
                    if probe_stalls {
                        match StallProbe::start() {
                            Ok(probe) => stall_probe = Some(probe),
                            Err(error) => {
                                result = Err(anyhow::Error::new(error)
                                    .context("cannot start the stall probe"));
                                break;
                            }
                        }
                    }
                    worker_cpu_start = worker_pid()
                        .and_then(|pid| Some((pid, process_cpu_s(pid)?, Instant::now())));
                    if let Some(spec) = paced {
                        let published_ns = event
                            .header
                            .trace
                            .get_ns(Stage::ReaderPublish)
                            .unwrap_or_else(monotonic_ns);
                        match PacedReferences::start(
                            &spec.peers,
                            frames.saturating_sub(1),
                            spec.period,
                            published_ns,
                            spec.worker_wait,
                        ) {
                            Ok(started) => references = Some(started),
                            Err(error) => {
                                result = Err(error);
                                break;
                            }
                        }
                    }
                }
                if event.radar_sequence + 1 >= frames {
                    break;
                }
            }
            Ok(None) => {}
            Err(error) => {
                result = Err(error.into());
                break;
            }
        }
        if let Err(error) = drain_misses(&misses, &mut measured) {
            result = Err(error);
            break;
        }
        if let Err(error) = supervisor.poll() {
            result = Err(error);
            break;
        }
        if last_event_at.elapsed() > silence_limit {
            tracing::warn!(
                received = measured.events_received,
                "no event for {} s: ending this run",
                silence_limit.as_secs()
            );
            break;
        }
    }
    measured.worker_cpu_percent = worker_cpu_start.and_then(|(pid, start_s, at)| {
        let used_s = process_cpu_s(pid)? - start_s;
        let wall_s = at.elapsed().as_secs_f64();
        (wall_s > 0.0).then(|| 100.0 * used_s / wall_s)
    });
    // The monitor reports a silence only after 1.5 periods: give it one.
    std::thread::sleep(Duration::from_millis(200));
    let drained = drain_misses(&misses, &mut measured);
    measured.events_lost_by_consumer = events.events_lost();
    measured.machine = stall_probe.map(StallProbe::finish);
    let paced_result = references.map(PacedReferences::finish).transpose();
    supervisor.stop()?;
    measured.paced = paced_result?;
    result.and(drained).map(|()| measured)
}

fn drain_misses(
    misses: &FrameSubscriber<DeadlineMiss>,
    measured: &mut PipelineMeasurement,
) -> anyhow::Result<()> {
    misses.clear_wakeups()?;
    while let Some(miss) = misses.receive()? {
        measured.count_miss(&miss);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use dimrad_ipc::payload::FrameHeader;
    use dimrad_ipc::trace::LatencyTrace;

    fn miss(kind: MissKind, stage: u32, latency_ns: u64, budget_ns: u64) -> DeadlineMiss {
        let mut trace = LatencyTrace::EMPTY;
        trace.stamp(Stage::WorkerReceive, 1_000_000);
        trace.stamp(Stage::ConsumerReceive, 3_000_000);
        DeadlineMiss {
            header: FrameHeader {
                layout_version: 1,
                source: 0,
                sequence: 0,
                frame_index: 0,
                t_ns: 9_000_000,
                trace,
            },
            kind: kind as u32,
            gait_phase: 0,
            stage,
            frames_missing: 0,
            latency_ns,
            budget_ns,
        }
    }

    #[test]
    fn a_late_hop_ends_at_its_stage_stamp_and_a_silence_when_it_was_noticed() {
        let hop = late_hop_span(&miss(
            MissKind::OverBudget,
            Stage::WorkerReceive as u32,
            600_000,
            500_000,
        ));
        assert_eq!((hop.span.start_ns, hop.span.end_ns), (400_000, 1_000_000));
        assert_eq!(hop.budget_ns, 500_000);
        let end_to_end = late_hop_span(&miss(MissKind::OverBudget, END_TO_END, 2_500_000, 0));
        assert_eq!(end_to_end.span.end_ns, 3_000_000);
        // A silence of 7 ms noticed at 9 ms, at a 4 ms frame period.
        let silence = silence_span(
            &miss(MissKind::SilentProducer, 0, 7_000_000, 6_000_000),
            4_000_000,
        );
        assert_eq!(
            (silence.span.start_ns, silence.span.end_ns),
            (2_000_000, 9_000_000)
        );
        assert_eq!(silence.budget_ns, 4_000_000);
        // Before any event gave the period: the monitor's limit.
        let early = silence_span(&miss(MissKind::SilentProducer, 0, 7_000_000, 6_000_000), 0);
        assert_eq!(early.budget_ns, 6_000_000);
    }
}
