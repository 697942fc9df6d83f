//! The loop's I/O: wake on radar frames and IMU samples, hand them to the
//! schedule (`crate::schedule`, which decides what runs and how long to
//! wait), run each frame it releases and publish its event.

use core::time::Duration;

use alloc_counter::allocations_on_this_thread;
use dimrad_core::clock::{seconds, to_ns};
use dimrad_core::imu::ImuSample as CoreSample;
use dimrad_core::radar_config::RadarConfig;
use dimrad_ipc::events::{StairEvent, StairStatus, StairTargets};
use dimrad_ipc::payload::{FrameHeader, ImuSample};
use dimrad_ipc::port::{FramePublisher, FrameSubscriber, PublishError, Received};
use dimrad_ipc::trace::Stage;
use dimrad_ipc::worker_state::{
    SnapshotStatus, WorkerStateRequest, WorkerStateSnapshot, MAX_WORKER_STATE_BYTES,
};
use dimrad_ipc::Ipc;
use dimrad_pipeline::FramePipeline;
use iceoryx2::prelude::*;

use crate::clock::{Clock, MonoTime, SystemClock};
use crate::event::{fill_event, fill_targets, FrameFacts};
use crate::imu_queue::QueuedSample;
use crate::input::{FrameFault, RadarFrame};
use crate::log_limit::LogRateLimit;
use crate::schedule::{ImuSilence, ReadyFrame, Schedule, ScheduleSettings, TurnReport};
use crate::settings::DspWorkerSettings;
use crate::types::{WorkerError, WorkerOptions, WorkerSummary, WARMUP_FRAMES};

/// Loans per processed frame: the event and the target list.
const LOANS_PER_FRAME: u64 = 2;

/// Everything the per-frame path touches, built at start-up.
struct FramePath<R: RadarFrame> {
    events: FramePublisher<StairEvent>,
    targets: FramePublisher<StairTargets>,
    snapshots: FramePublisher<WorkerStateSnapshot>,
    /// A state request to answer before the next frame is dimensioned.
    state_requested: Option<u64>,
    pipeline: FramePipeline,
    scratch: R::Scratch,
    schedule: Schedule<Received<R>>,
    /// The IMU's silence limit, ms (for the log line).
    imu_timeout_ms: u64,
    origin_ns: u64,
    frame_period_ns: u64,
    summary: WorkerSummary,
    logs: FrameLogs,
}

/// The messages of the per-frame thread, each kind rate-limited on its
/// own (`crate::log_limit`).
#[derive(Debug, Default)]
struct FrameLogs {
    layout_mismatch: LogRateLimit,
    event_dropped: LogRateLimit,
    targets_dropped: LogRateLimit,
    snapshot_dropped: LogRateLimit,
    snapshot_too_large: LogRateLimit,
    radar_deadline: LogRateLimit,
    /// Apart from `imu_resumed`: the end of a silence is told even when
    /// it follows its start within the interval.
    imu_silent: LogRateLimit,
    imu_resumed: LogRateLimit,
}

impl FrameLogs {
    /// Every kind, named as in the stop report.
    fn kinds(&self) -> [(&'static str, &LogRateLimit); 8] {
        [
            ("radar_layout_mismatch", &self.layout_mismatch),
            ("stair_event_dropped", &self.event_dropped),
            ("target_list_dropped", &self.targets_dropped),
            ("state_snapshot_dropped", &self.snapshot_dropped),
            ("state_snapshot_too_large", &self.snapshot_too_large),
            ("radar_deadline_missed", &self.radar_deadline),
            ("imu_silent", &self.imu_silent),
            ("imu_resumed", &self.imu_resumed),
        ]
    }

    /// Messages held back since the start, all kinds.
    fn held_back_total(&self) -> u64 {
        self.kinds()
            .iter()
            .map(|(_, limit)| limit.held_back_total())
            .sum()
    }

    /// Logs, when the worker stops, the messages held back since the last
    /// one of each kind.
    fn report_held_back(&self) {
        for (kind, limit) in self.kinds() {
            if limit.held_back() > 0 {
                tracing::warn!(
                    kind,
                    held_back = limit.held_back(),
                    "messages of this kind were held back since the last one logged"
                );
            }
        }
    }
}

impl<R: RadarFrame> FramePath<R> {
    fn t_s(&self, t_ns: u64) -> f64 {
        seconds(t_ns.saturating_sub(self.origin_ns))
    }

    /// Hands every IMU sample received to the schedule.
    fn take_imu(
        &mut self,
        imu: &FrameSubscriber<ImuSample>,
        now: MonoTime,
    ) -> Result<(), WorkerError> {
        while let Some(sample) = imu.receive()? {
            let queued = QueuedSample {
                sample: CoreSample {
                    t_s: self.t_s(sample.header.t_ns),
                    accel_mps2: sample.accel_mps2,
                    gyro_radps: sample.gyro_radps,
                },
                index: sample.header.frame_index,
                t_ns: sample.header.t_ns,
            };
            self.schedule.on_imu_sample(queued, now, &mut self.pipeline);
            self.summary.imu_samples += 1;
        }
        Ok(())
    }

    /// Runs every frame the schedule releases, in order.
    fn run_ready_frames(
        &mut self,
        radar: &FrameSubscriber<R>,
        clock: &impl Clock,
    ) -> Result<(), WorkerError> {
        loop {
            let now = clock.now();
            if self.schedule.wants_frame() {
                if let Some(frame) = radar.receive()? {
                    let t_s = self.t_s(frame.header().t_ns);
                    self.schedule.on_frame(frame, t_s, now);
                }
            }
            let Some(ready) = self.schedule.next_frame(now, &mut self.pipeline) else {
                return Ok(());
            };
            self.process(ready);
        }
    }

    /// One frame through the chain (its IMU samples already in it), then
    /// its event and target list.
    fn process(&mut self, ready: ReadyFrame<Received<R>>) {
        let ReadyFrame {
            frame,
            t_s,
            waited_for_imu,
        } = ready;
        if !waited_for_imu {
            self.summary.frames_not_waited_for_imu += 1;
        }
        let mut header = *frame.header();
        header
            .trace
            .stamp(Stage::WorkerReceive, frame.received_ns());
        if let Some(request_id) = self.state_requested.take() {
            self.publish_state(request_id, &header, t_s);
        }
        let fault = frame.fault(&self.scratch);
        if let Some(mismatch @ FrameFault::LayoutMismatch { .. }) = fault {
            self.summary.radar_layout_mismatches += 1;
            if let Some(held_back) = self.logs.layout_mismatch.admit(SystemClock.now()) {
                tracing::error!(
                    frame = header.frame_index,
                    held_back,
                    "a radar frame of another layout than the worker's ({mismatch}): the sensor \
                     and the worker are configured differently; such frames give sensor-fault \
                     events (counted in radar_layout_mismatches)"
                );
            }
        }
        let result = fault
            .is_none()
            .then(|| frame.process(&mut self.scratch, &mut self.pipeline, t_s));
        header.trace.stamp_now(Stage::DspDone);
        if let Some(published_ns) = header.trace.get_ns(Stage::ReaderPublish) {
            self.schedule
                .on_reader_published(MonoTime::from_ns(published_ns));
        }
        let facts = FrameFacts {
            header,
            t_s,
            frame_period_ns: self.frame_period_ns,
            fault,
        };
        let summary = &mut self.summary;
        summary.frames_processed += 1;
        let mut status = StairStatus::NoStairs as u32;
        let published = self.events.publish(|out| {
            fill_event(out, &facts, result.as_ref());
            status = out.status;
        });
        if status == StairStatus::SensorFault as u32 {
            summary.sensor_faults += 1;
        }
        match published {
            Ok(_) | Err(PublishError::Notify(_)) => summary.events_published += 1,
            Err(error) => {
                summary.publish_errors += 1;
                if let Some(held_back) = self.logs.event_dropped.admit(SystemClock.now()) {
                    tracing::error!(held_back, "stair event dropped: {error}");
                }
            }
        }
        if let Err(error) = self
            .targets
            .publish(|out| fill_targets(out, &facts, result.as_ref()))
        {
            if !matches!(error, PublishError::Notify(_)) {
                summary.publish_errors += 1;
                if let Some(held_back) = self.logs.targets_dropped.admit(SystemClock.now()) {
                    tracing::error!(held_back, "target list dropped: {error}");
                }
            }
        }
        tracing::debug!(
            frame = facts.header.frame_index,
            t_s,
            status,
            "frame processed"
        );
    }
}

impl<R: RadarFrame> FramePath<R> {
    /// Takes the state requests that arrived; the latest is answered
    /// before the next frame is dimensioned.
    fn take_state_requests(
        &mut self,
        requests: &FrameSubscriber<WorkerStateRequest>,
    ) -> Result<(), WorkerError> {
        while let Some(request) = requests.receive()? {
            self.state_requested = Some(request.request_id);
        }
        Ok(())
    }

    /// Publishes the chain's state as it is before the frame of `header`
    /// (at `t_s`) is dimensioned: written into the loaned sample, no
    /// allocation.
    fn publish_state(&mut self, request_id: u64, header: &FrameHeader, t_s: f64) {
        let pipeline = &self.pipeline;
        let last_fed = self.schedule.last_imu_fed();
        let origin_ns = self.origin_ns;
        let mut status = SnapshotStatus::Saved;
        let published = self.snapshots.publish(|out| {
            out.header.frame_index = header.frame_index;
            out.header.t_ns = header.t_ns;
            out.request_id = request_id;
            out.clock_origin_ns = origin_ns;
            let (index, t_ns) = last_fed.unwrap_or((0, 0));
            out.last_imu_index = index;
            out.last_imu_t_ns = t_ns;
            out.imu_taken = u32::from(last_fed.is_some());
            match pipeline.save_state(t_s, &mut out.state) {
                Ok(written) => out.state_len = written as u64,
                Err(_) => {
                    status = SnapshotStatus::TooLarge;
                    out.state_len = 0;
                }
            }
            out.status = status as u32;
        });
        self.summary.state_snapshots += 1;
        if status == SnapshotStatus::TooLarge {
            self.summary.state_snapshots_too_large += 1;
        }
        let too_large_logged = (status == SnapshotStatus::TooLarge)
            .then(|| self.logs.snapshot_too_large.admit(SystemClock.now()))
            .flatten();
        if let Some(held_back) = too_large_logged {
            tracing::error!(
                frame = header.frame_index,
                held_back,
                "the chain's state does not fit in a snapshot of {MAX_WORKER_STATE_BYTES} bytes: \
                 the requester is told so (counted in state_snapshots_too_large)"
            );
        }
        if let Err(error) = published {
            if !matches!(error, PublishError::Notify(_)) {
                self.summary.publish_errors += 1;
                if let Some(held_back) = self.logs.snapshot_dropped.admit(SystemClock.now()) {
                    tracing::error!(held_back, "worker state snapshot dropped: {error}");
                }
            }
        }
    }
}

/// Logs what a turn brought: a radar past its deadline, an IMU that went
/// silent (frames are then flagged as sensor faults, never given a stale
/// γ) or came back; rate-limited, as everything the per-frame thread logs.
fn report_turn(
    report: TurnReport,
    logs: &mut FrameLogs,
    now: MonoTime,
    radar_deadline: Duration,
    imu_timeout_ms: u64,
) {
    if report.radar_deadline_missed {
        if let Some(held_back) = logs.radar_deadline.admit(now) {
            tracing::warn!(
                deadline_ms = radar_deadline.as_millis() as u64,
                held_back,
                "no radar frame within the deadline"
            );
        }
    }
    match report.imu_silence {
        Some(ImuSilence::Began) => {
            if let Some(held_back) = logs.imu_silent.admit(now) {
                tracing::warn!(
                    timeout_ms = imu_timeout_ms,
                    held_back,
                    "the IMU is silent: frames run without γ and their events are flagged as \
                     sensor faults until it resumes"
                );
            }
        }
        Some(ImuSilence::Ended) => {
            if let Some(held_back) = logs.imu_resumed.admit(now) {
                tracing::info!(
                    held_back,
                    "the IMU resumed: frames wait for its samples again"
                );
            }
        }
        None => {}
    }
}

/// Allocations of one turn of the loop, split into ours and iceoryx2's.
fn account_allocations(
    summary: &mut WorkerSummary,
    allocations_per_publish: u64,
    (frames_before, snapshots_before): (u64, u64),
    turn_allocations: u64,
    waitset_allocations: u64,
) {
    if frames_before < WARMUP_FRAMES {
        return;
    }
    let published = (summary.frames_processed - frames_before) * LOANS_PER_FRAME
        + (summary.state_snapshots - snapshots_before);
    let loans = published * allocations_per_publish;
    let loans = loans.min(turn_allocations);
    summary.iceoryx2_loan_allocations += loans;
    summary.steady_state_allocations += turn_allocations - loans;
    summary.iceoryx2_waitset_allocations += waitset_allocations;
}

/// Polls both subscribers until one has a frame (true) or `clock`
/// reaches `until` (false).
fn poll_for_input<R: RadarFrame>(
    radar: &FrameSubscriber<R>,
    imu: &FrameSubscriber<ImuSample>,
    clock: &impl Clock,
    until: MonoTime,
) -> Result<bool, WorkerError> {
    loop {
        if radar.has_frames()? || imu.has_frames()? {
            return Ok(true);
        }
        if clock.now() >= until {
            return Ok(false);
        }
        core::hint::spin_loop();
    }
}

/// Runs the worker on radar frames of type `R`.
pub(crate) fn run<R: RadarFrame>(
    ipc: &Ipc,
    radar_config: &RadarConfig,
    pipeline: FramePipeline,
    settings: &DspWorkerSettings,
    options: &WorkerOptions,
) -> Result<WorkerSummary, WorkerError> {
    let clock = SystemClock;
    let scratch = R::scratch(radar_config).map_err(|error| WorkerError::RawLayout {
        path: settings.radar_cfg.clone(),
        source: error,
    })?;
    let frame_period_s = radar_config.derived().frame_period_s;
    let schedule_settings = ScheduleSettings {
        strategy: settings.wait_strategy,
        spin: Duration::from_micros(settings.spin_us),
        wake_before: Duration::from_micros(settings.wake_before_us),
        frame_period: Duration::from_nanos(to_ns(frame_period_s)),
        imu_timeout: Duration::from_millis(settings.imu_timeout_ms),
        max_hold: Duration::from_millis(settings.max_frame_hold_ms),
        imu_queue_capacity: settings.imu_queue_capacity,
    };
    let radar_deadline = schedule_settings.radar_deadline();
    // Subscribers first: a supervisor starts the readers once they exist.
    let state_requests = ipc.subscriber::<WorkerStateRequest>()?;
    let imu = ipc.subscriber::<ImuSample>()?;
    let radar = ipc.subscriber::<R>()?;
    let mut path = FramePath::<R> {
        events: ipc.publisher::<StairEvent>(Stage::EventPublish)?,
        targets: ipc.publisher::<StairTargets>(Stage::EventPublish)?,
        snapshots: ipc.publisher::<WorkerStateSnapshot>(Stage::EventPublish)?,
        state_requested: None,
        pipeline,
        scratch,
        schedule: Schedule::new(schedule_settings, clock.now()),
        imu_timeout_ms: settings.imu_timeout_ms,
        origin_ns: options.clock_origin_ns,
        frame_period_ns: to_ns(frame_period_s),
        summary: WorkerSummary::default(),
        logs: FrameLogs::default(),
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(WorkerError::WaitSetCreate)?;
    // The radar deadline is kept by the schedule, from the frames
    // processed, not with a WaitSet deadline: a frame taken by polling, or
    // whose wake-up was cleared in a turn woken by the IMU, never reaches
    // the WaitSet, whose deadline would then fire although frames keep
    // coming.
    let _radar_guard = waitset
        .attach_notification(radar.wake_source())
        .map_err(WorkerError::WaitSetAttach)?;
    let _imu_guard = waitset
        .attach_notification(imu.wake_source())
        .map_err(WorkerError::WaitSetAttach)?;
    tracing::info!(
        service = %ipc.service_name::<R>(),
        deadline_ms = radar_deadline.as_millis() as u64,
        "DSP worker ready"
    );
    while !options.shutdown.is_requested()
        && (options.max_frames == 0 || path.summary.frames_processed < options.max_frames)
    {
        let before_wait = allocations_on_this_thread();
        let plan = path.schedule.plan_wait(clock.now());
        let mut woke = false;
        waitset
            .wait_and_process_once_with_timeout(
                |_| {
                    woke = true;
                    CallbackProgression::Continue
                },
                plan.block_for,
            )
            .map_err(WorkerError::WaitSetRun)?;
        // Time-triggered: woken by the timeout shortly before the next
        // frame is due, poll for it.
        if let (false, Some(window)) = (woke, plan.poll) {
            if clock.now() >= window.from {
                poll_for_input(&radar, &imu, &clock, window.until)?;
            }
        }
        let waitset_allocations = allocations_on_this_thread() - before_wait;
        let turn_start = allocations_on_this_thread();
        let frames_before = path.summary.frames_processed;
        let snapshots_before = path.summary.state_snapshots;
        radar.clear_wakeups()?;
        imu.clear_wakeups()?;
        path.take_state_requests(&state_requests)?;
        path.take_imu(&imu, clock.now())?;
        path.run_ready_frames(&radar, &clock)?;
        let report = path.schedule.end_turn(clock.now());
        let turn_allocations = allocations_on_this_thread() - turn_start;
        account_allocations(
            &mut path.summary,
            path.events.allocations_per_publish(),
            (frames_before, snapshots_before),
            turn_allocations,
            waitset_allocations,
        );
        // Logged after the turn's allocations are counted.
        report_turn(
            report,
            &mut path.logs,
            clock.now(),
            radar_deadline,
            path.imu_timeout_ms,
        );
    }
    path.logs.report_held_back();
    path.summary.log_messages_held_back = path.logs.held_back_total();
    let schedule = &path.schedule;
    path.summary.radar_deadline_misses = schedule.radar_deadline_misses();
    path.summary.imu_fed_early = schedule.imu_fed_early();
    path.summary.radar_frames_lost = radar.frames_lost();
    path.summary.imu_samples_lost = imu.frames_lost();
    path.summary.datagrams_rejected = radar.datagrams_rejected() + imu.datagrams_rejected();
    Ok(path.summary)
}
