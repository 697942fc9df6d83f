//! The deadline monitor process (`dimrad-deadline-monitor`): reads every
//! stair event's latency trace and checks it against the budget of the
//! gait phase the frame was taken in (docs/running.md, "Budgets").
//!
//! - [`settings`]: `[deadline_monitor]` of `config/dimrad.toml`.
//! - [`run`]: the loop until SIGINT/SIGTERM, returning a [`MonitorSummary`].
//!
//! A deadline miss is a frame over budget (a hop or end to end), radar
//! frames missing between two events (frame index gap: the worker or a
//! reader lost them, or was restarted), or no event within 1.5 frame
//! periods (a silent producer). Each miss is published on
//! `{prefix}/deadline/misses` at once and logged with the report of its
//! window (one line per window, not per miss: no formatting per event). Once a second p50/p99/p99.9/max
//! per hop and end to end (preallocated HdrHistograms), the miss counts and
//! the frames dropped are published on `{prefix}/deadline/report` and logged.

pub mod cli;
mod latency;
pub use dimrad_settings::deadline_monitor as settings;

use core::time::Duration;
use std::time::Instant;

use alloc_counter::allocations_on_this_thread;
use dimrad_ipc::events::{
    DeadlineMiss, DeadlineReport, MissKind, StairEvent, END_TO_END, GAIT_UNKNOWN,
};
use dimrad_ipc::payload::GAIT_SWING;
use dimrad_ipc::port::{FramePublisher, PortError, PublishError, ReceiveFrameError};
use dimrad_ipc::trace::{monotonic_ns, LatencyTrace, Stage};
use dimrad_ipc::{Ipc, IpcOpenError, IpcSettings};
use dimrad_runtime::runtime::Shutdown;
use serde::Serialize;
use thiserror::Error;

use dimrad_core::settings::InvalidSetting;
use latency::LatencyWindow;
pub use settings::{DeadlineMonitorSettings, PhaseBudget};

/// The iceoryx2 node name of the monitor.
pub const NODE_NAME: &str = "dimrad-deadline-monitor";
/// The longest a wait blocks, so that a shutdown request is seen.
const POLL_INTERVAL: Duration = Duration::from_millis(100);
/// Events seen before the steady state begins (first loans, caches).
pub const WARMUP_FRAMES: u64 = 2;

/// Why the monitor stopped with an error.
#[derive(Debug, Error)]
pub enum MonitorError {
    /// A setting is out of range.
    #[error("deadline_monitor.{0}")]
    Setting(#[from] InvalidSetting),
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Ipc(#[from] IpcOpenError),
    /// A service could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// Receiving failed.
    #[error(transparent)]
    Receive(#[from] ReceiveFrameError),
}

/// Counters of one run, printed as one JSON line when the monitor stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MonitorSummary {
    /// Events received.
    pub frames_seen: u64,
    /// Radar frames that never became events.
    pub frames_dropped: u64,
    /// Events this monitor lost itself (it read too slowly).
    pub events_lost: u64,
    /// Frames over a budget (each frame counted once).
    pub misses_over_budget: u64,
    /// Gaps.
    pub misses_gap: u64,
    /// Silences.
    pub misses_silent: u64,
    /// Reports published.
    pub reports: u64,
    /// Heap allocations of the loop after the warm-up ([`WARMUP_FRAMES`]
    /// events and the first report), iceoryx2's loan allocations and its
    /// wait excluded.
    pub steady_state_allocations: u64,
    /// iceoryx2 0.10's per-loan allocations (misses, reports) in the same span.
    pub iceoryx2_loan_allocations: u64,
    /// Allocations inside iceoryx2's listener wait in the same span.
    pub iceoryx2_wait_allocations: u64,
}

/// Everything [`run`] needs besides the settings.
#[derive(Debug)]
pub struct MonitorOptions {
    /// iceoryx2 configuration and service prefix.
    pub ipc: IpcSettings,
    /// Raised by SIGINT/SIGTERM.
    pub shutdown: Shutdown,
}

impl From<dimrad_runtime::startup::Started> for MonitorOptions {
    /// The start-up's IPC settings and shutdown flag.
    fn from(started: dimrad_runtime::startup::Started) -> Self {
        Self {
            ipc: started.ipc,
            shutdown: started.shutdown,
        }
    }
}

/// The monitor's state between events.
struct Monitor {
    settings: DeadlineMonitorSettings,
    misses: FramePublisher<DeadlineMiss>,
    reports: FramePublisher<DeadlineReport>,
    window: LatencyWindow,
    summary: MonitorSummary,
    last_frame_index: Option<u64>,
    last_event_at: Option<Instant>,
    last_phase: u32,
    frame_period: Duration,
    silent_since: Option<Instant>,
    /// The largest over-budget latency since the last report.
    worst_in_window: Option<WorstMiss>,
    /// Over budget, gaps, silences and frames dropped at the last report.
    logged_misses: [u64; 4],
}

/// The worst over-budget frame of a report window.
#[derive(Debug, Clone, Copy)]
struct WorstMiss {
    frame: u64,
    stage: u32,
    latency_ns: u64,
    budget_ns: u64,
}

impl Monitor {
    fn budget(&self, phase: u32) -> &PhaseBudget {
        if phase == GAIT_SWING {
            &self.settings.swing
        } else {
            &self.settings.stance
        }
    }

    fn publish_miss(&mut self, fill: impl FnOnce(&mut DeadlineMiss)) {
        let result = self.misses.publish(|miss| {
            miss.header.t_ns = monotonic_ns();
            miss.stage = 0;
            miss.frames_missing = 0;
            miss.latency_ns = 0;
            miss.budget_ns = 0;
            fill(miss);
        });
        if let Err(error) = result {
            if !matches!(error, PublishError::Notify(_)) {
                tracing::error!("deadline miss not published: {error}");
            }
        }
    }

    fn on_event(&mut self, event: &StairEvent, received_ns: u64, now: Instant) {
        let mut trace = event.header.trace;
        trace.stamp(Stage::ConsumerReceive, received_ns);
        let index = event.header.frame_index;
        self.summary.frames_seen += 1;
        self.silent_since = None;
        if let Some(last) = self.last_frame_index {
            if index > last + 1 {
                let missing = index - last - 1;
                self.summary.frames_dropped += missing;
                self.summary.misses_gap += 1;
                let phase = self.last_phase;
                self.publish_miss(|miss| {
                    miss.header.frame_index = last + 1;
                    miss.kind = MissKind::SequenceGap as u32;
                    miss.gait_phase = phase;
                    miss.frames_missing = u32::try_from(missing).unwrap_or(u32::MAX);
                });
            }
        }
        self.last_frame_index = Some(index);
        self.last_event_at = Some(now);
        self.last_phase = event.gait_phase;
        if event.frame_period_ns > 0 {
            self.frame_period = Duration::from_nanos(event.frame_period_ns);
        }
        self.check_budget(event, &trace);
    }

    fn check_budget(&mut self, event: &StairEvent, trace: &LatencyTrace) {
        let budget = *self.budget(event.gait_phase);
        let hop_budgets = budget.hops_ns();
        let mut worst: Option<(u32, u64, u64)> = None;
        for (hop, stages) in Stage::ALL.windows(2).enumerate() {
            let Some(latency_ns) = trace.between_ns(stages[0], stages[1]) else {
                continue;
            };
            self.window.record_hop(hop, latency_ns);
            if latency_ns > hop_budgets[hop] && worst.is_none() {
                worst = Some((stages[1] as u32, latency_ns, hop_budgets[hop]));
            }
        }
        if let Some(latency_ns) =
            trace.between_ns(Stage::AcquisitionComplete, Stage::ConsumerReceive)
        {
            self.window.record_end_to_end(latency_ns);
            if latency_ns > budget.end_to_end_ns() {
                worst = Some((END_TO_END, latency_ns, budget.end_to_end_ns()));
            }
        }
        let Some((stage, latency_ns, budget_ns)) = worst else {
            return;
        };
        self.summary.misses_over_budget += 1;
        if self
            .worst_in_window
            .is_none_or(|worst| latency_ns > worst.latency_ns)
        {
            self.worst_in_window = Some(WorstMiss {
                frame: event.header.frame_index,
                stage,
                latency_ns,
                budget_ns,
            });
        }
        let header = event.header;
        let phase = event.gait_phase;
        self.publish_miss(|miss| {
            miss.header.frame_index = header.frame_index;
            miss.header.source = header.source;
            miss.header.trace = *trace;
            miss.kind = MissKind::OverBudget as u32;
            miss.gait_phase = phase;
            miss.stage = stage;
            miss.latency_ns = latency_ns;
            miss.budget_ns = budget_ns;
        });
    }

    fn check_silence(&mut self, now: Instant) {
        let (Some(last), None) = (self.last_event_at, self.silent_since) else {
            return;
        };
        let limit = self
            .frame_period
            .mul_f64(self.settings.silence_frame_periods);
        let silent = now.duration_since(last);
        if silent <= limit {
            return;
        }
        self.silent_since = Some(last);
        self.summary.misses_silent += 1;
        let (frame, phase) = (self.last_frame_index.unwrap_or(0), self.last_phase);
        self.publish_miss(|miss| {
            miss.header.frame_index = frame;
            miss.kind = MissKind::SilentProducer as u32;
            miss.gait_phase = phase;
            miss.latency_ns = silent.as_nanos() as u64;
            miss.budget_ns = limit.as_nanos() as u64;
        });
    }

    /// How long the loop may sleep before the silence check is due.
    fn sleep_limit(&self, now: Instant, next_report: Instant) -> Duration {
        let mut limit = POLL_INTERVAL.min(next_report.saturating_duration_since(now));
        if let (Some(last), None) = (self.last_event_at, self.silent_since) {
            let due = last
                + self
                    .frame_period
                    .mul_f64(self.settings.silence_frame_periods);
            limit = limit.min(due.saturating_duration_since(now) + Duration::from_millis(1));
        }
        limit.max(Duration::from_millis(1))
    }

    /// Logs the misses of the report window that ends now, if any: one
    /// line per window, not one per miss, so that a burst of misses costs
    /// no formatting on the per-event path (each miss is published on
    /// `deadline/misses` as it happens).
    fn log_window_misses(&mut self) {
        let summary = &self.summary;
        let counts = [
            summary.misses_over_budget,
            summary.misses_gap,
            summary.misses_silent,
            summary.frames_dropped,
        ];
        let [over_budget, gaps, silences, dropped] =
            core::array::from_fn(|i| counts[i] - self.logged_misses[i]);
        self.logged_misses = counts;
        if over_budget + gaps + silences == 0 {
            return;
        }
        let worst = self.worst_in_window.take();
        tracing::warn!(
            over_budget,
            gaps,
            frames_missing = dropped,
            silences,
            worst_frame = worst.map(|w| w.frame),
            worst_stage = worst.map(|w| w.stage),
            worst_latency_us = worst.map(|w| w.latency_ns / 1000),
            worst_budget_us = worst.map(|w| w.budget_ns / 1000),
            "deadline misses in this report window"
        );
    }

    fn report(&mut self, window: Duration) {
        self.log_window_misses();
        let summary = &self.summary;
        let stats = self.window.take();
        let result = self.reports.publish(|report| {
            report.header.t_ns = monotonic_ns();
            report.window_ns = window.as_nanos() as u64;
            report.frames_seen = summary.frames_seen;
            report.frames_dropped = summary.frames_dropped;
            report.misses_over_budget = summary.misses_over_budget;
            report.misses_gap = summary.misses_gap;
            report.misses_silent = summary.misses_silent;
            report.hops = stats.hops;
            report.end_to_end = stats.end_to_end;
        });
        if let Err(error) = result {
            if !matches!(error, PublishError::Notify(_)) {
                tracing::error!("deadline report not published: {error}");
            }
        }
        self.summary.reports += 1;
        let e2e = stats.end_to_end;
        let dsp = stats.hops[Stage::DspDone as usize - 1];
        tracing::info!(
            frames = e2e.count,
            e2e_p50_us = e2e.p50_ns / 1000,
            e2e_p99_us = e2e.p99_ns / 1000,
            e2e_p999_us = e2e.p999_ns / 1000,
            e2e_max_us = e2e.max_ns / 1000,
            dsp_p50_us = dsp.p50_ns / 1000,
            dsp_max_us = dsp.max_ns / 1000,
            misses_over_budget = self.summary.misses_over_budget,
            misses_gap = self.summary.misses_gap,
            misses_silent = self.summary.misses_silent,
            frames_dropped = self.summary.frames_dropped,
            "deadline report"
        );
        for (hop, stats) in stats.hops.iter().enumerate() {
            tracing::debug!(
                hop = Stage::ALL[hop + 1].name(),
                p50_us = stats.p50_ns / 1000,
                p99_us = stats.p99_ns / 1000,
                p999_us = stats.p999_ns / 1000,
                max_us = stats.max_ns / 1000,
                "hop latency"
            );
        }
    }
}

/// Runs the monitor until shutdown.
pub fn run(
    settings: &DeadlineMonitorSettings,
    options: &MonitorOptions,
) -> Result<MonitorSummary, MonitorError> {
    settings.validate()?;
    let ipc = Ipc::open_exclusive(&options.ipc, NODE_NAME)?;
    let events = ipc.subscriber::<StairEvent>()?;
    let mut monitor = Monitor {
        settings: *settings,
        misses: ipc.publisher::<DeadlineMiss>(Stage::EventPublish)?,
        reports: ipc.publisher::<DeadlineReport>(Stage::EventPublish)?,
        window: LatencyWindow::new(),
        summary: MonitorSummary::default(),
        last_frame_index: None,
        last_event_at: None,
        last_phase: GAIT_UNKNOWN,
        frame_period: Duration::from_millis(100),
        silent_since: None,
        worst_in_window: None,
        logged_misses: [0; 4],
    };
    tracing::info!(service = %ipc.service_name::<StairEvent>(), "deadline monitor ready");
    let interval = settings.report_interval();
    let mut window_start = Instant::now();
    while !options.shutdown.is_requested() {
        let steady = monitor.summary.frames_seen >= WARMUP_FRAMES && monitor.summary.reports > 0;
        let before_wait = allocations_on_this_thread();
        let now = Instant::now();
        events.wait(monitor.sleep_limit(now, window_start + interval))?;
        let turn_start = allocations_on_this_thread();
        let sent_before = monitor.misses.frames_sent() + monitor.reports.frames_sent();
        while let Some(event) = events.receive()? {
            monitor.on_event(&event, event.received_ns(), Instant::now());
        }
        let now = Instant::now();
        monitor.check_silence(now);
        if now >= window_start + interval {
            monitor.report(now - window_start);
            window_start = now;
        }
        if steady {
            let turn = allocations_on_this_thread() - turn_start;
            let sent = monitor.misses.frames_sent() + monitor.reports.frames_sent() - sent_before;
            let loans = (sent * monitor.misses.allocations_per_publish()).min(turn);
            let summary = &mut monitor.summary;
            summary.iceoryx2_wait_allocations += turn_start - before_wait;
            summary.iceoryx2_loan_allocations += loans;
            summary.steady_state_allocations += turn - loans;
        }
    }
    monitor.summary.events_lost = events.frames_lost();
    Ok(monitor.summary)
}
