//! The event-driven loop: wake on radar frames and IMU samples, queue the
//! IMU, run each frame once the IMU has passed it, publish its event.

use core::time::Duration;
use std::time::Instant;

use alloc_counter::allocations_on_this_thread;
use dimrad_core::clock::{seconds, to_ns};
use dimrad_core::imu::ImuSample as CoreSample;
use dimrad_core::radar_config::RadarConfig;
use dimrad_ipc::events::{StairEvent, StairStatus, StairTargets};
use dimrad_ipc::payload::{FrameHeader, ImuSample};
use dimrad_ipc::port::{FramePublisher, FrameSubscriber, PublishError, Received};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::worker_state::{
    SnapshotStatus, WorkerStateRequest, WorkerStateSnapshot, MAX_WORKER_STATE_BYTES,
};
use dimrad_ipc::Ipc;
use dimrad_pipeline::FramePipeline;
use iceoryx2::prelude::*;

use crate::event::{fill_event, fill_targets, FrameFacts};
use crate::imu_queue::{ImuQueue, QueuedSample};
use crate::imu_watch::{ImuDecision, ImuWatch};
use crate::input::{FrameFault, RadarFrame};
use crate::{
    DspWorkerSettings, WaitStrategy, WorkerError, WorkerOptions, WorkerSummary, WARMUP_FRAMES,
};

/// The longest a wait blocks, so that a shutdown request is seen.
const POLL_INTERVAL: Duration = Duration::from_millis(100);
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
    queue: ImuQueue,
    pending: Option<Received<R>>,
    pending_since: Instant,
    imu_watch: ImuWatch,
    /// The IMU's silence limit, ms (for the log line).
    imu_timeout_ms: u64,
    origin_ns: u64,
    frame_period_ns: u64,
    summary: WorkerSummary,
    /// When the last frame processed was published by its reader
    /// (CLOCK_MONOTONIC ns): the next is expected one period later.
    last_published_ns: Option<u64>,
    /// The IMU's silence began or ended in this turn of the loop (logged
    /// after it).
    imu_silence_changed: bool,
}

impl<R: RadarFrame> FramePath<R> {
    /// When the next frame of the periodic radar should arrive
    /// (CLOCK_MONOTONIC ns), if a frame has been seen and none is pending.
    fn next_frame_due_ns(&self) -> Option<u64> {
        if self.pending.is_some() {
            return None;
        }
        self.last_published_ns
            .map(|published_ns| published_ns.saturating_add(self.frame_period_ns))
    }

    fn t_s(&self, t_ns: u64) -> f64 {
        seconds(t_ns.saturating_sub(self.origin_ns))
    }

    /// Takes every queued IMU sample into the queue.
    fn take_imu(&mut self, imu: &FrameSubscriber<ImuSample>) -> Result<(), WorkerError> {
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
            self.queue.push(queued, &mut self.pipeline);
            self.summary.imu_samples += 1;
            if self.imu_watch.on_sample(Instant::now()) {
                self.imu_silence_changed = true;
            }
        }
        Ok(())
    }

    /// How long the loop may sleep before the pending frame must run.
    fn sleep_limit(&self, now: Instant) -> Duration {
        if self.pending.is_none() {
            return POLL_INTERVAL;
        }
        self.imu_watch
            .wait_left(self.pending_since, now)
            .clamp(Duration::from_millis(1), POLL_INTERVAL)
    }

    /// Runs every frame that is ready, in order.
    fn run_ready_frames(&mut self, radar: &FrameSubscriber<R>) -> Result<(), WorkerError> {
        loop {
            let now = Instant::now();
            if self.pending.is_none() {
                self.pending = radar.receive()?;
                self.pending_since = now;
            }
            let Some(frame) = &self.pending else {
                return Ok(());
            };
            let imu_reached = self.queue.has_reached(self.t_s(frame.header().t_ns));
            let was_silent = self.imu_watch.is_silent();
            let ImuDecision::Run { waited_for_imu } =
                self.imu_watch.decide(imu_reached, self.pending_since, now)
            else {
                return Ok(());
            };
            if !waited_for_imu {
                self.summary.frames_not_waited_for_imu += 1;
            }
            if self.imu_watch.is_silent() != was_silent {
                self.imu_silence_changed = true;
            }
            if let Some(frame) = self.pending.take() {
                self.process(&frame);
            }
        }
    }

    /// One frame through the chain, then its event and target list.
    fn process(&mut self, frame: &Received<R>) {
        let mut header = *frame.header();
        header
            .trace
            .stamp(Stage::WorkerReceive, frame.received_ns());
        let t_s = self.t_s(header.t_ns);
        self.queue.feed_until(t_s, &mut self.pipeline);
        if let Some(request_id) = self.state_requested.take() {
            self.publish_state(request_id, &header, t_s);
        }
        let fault = frame.fault(&self.scratch);
        if let Some(mismatch @ FrameFault::LayoutMismatch { .. }) = fault {
            self.summary.radar_layout_mismatches += 1;
            if self.summary.radar_layout_mismatches == 1 {
                tracing::error!(
                    frame = header.frame_index,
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
            self.last_published_ns = Some(published_ns);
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
                tracing::error!("stair event dropped: {error}");
            }
        }
        if let Err(error) = self
            .targets
            .publish(|out| fill_targets(out, &facts, result.as_ref()))
        {
            if !matches!(error, PublishError::Notify(_)) {
                summary.publish_errors += 1;
                tracing::error!("target list dropped: {error}");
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
        let last_fed = self.queue.last_fed();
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
        // Logged once: a requester that keeps asking must not fill the log
        // from the per-frame thread.
        if status == SnapshotStatus::TooLarge && self.summary.state_snapshots_too_large == 1 {
            tracing::error!(
                frame = header.frame_index,
                "the chain's state does not fit in a snapshot of {MAX_WORKER_STATE_BYTES} bytes: \
                 the requester is told so (counted in state_snapshots_too_large)"
            );
        }
        if let Err(error) = published {
            if !matches!(error, PublishError::Notify(_)) {
                self.summary.publish_errors += 1;
                tracing::error!("worker state snapshot dropped: {error}");
            }
        }
    }
}

/// Logs an IMU that went silent (frames are then flagged as sensor faults,
/// never given a stale γ) or came back.
fn report_imu_silence<R: RadarFrame>(path: &FramePath<R>) {
    if path.imu_watch.is_silent() {
        tracing::warn!(
            timeout_ms = path.imu_timeout_ms,
            "the IMU is silent: frames run without γ and their events are flagged as \
             sensor faults until it resumes"
        );
    } else {
        tracing::info!("the IMU resumed: frames wait for its samples again");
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

/// Polls both subscribers until one has a frame (true) or CLOCK_MONOTONIC
/// reaches `until_ns` (false).
fn poll_for_input<R: RadarFrame>(
    radar: &FrameSubscriber<R>,
    imu: &FrameSubscriber<ImuSample>,
    until_ns: u64,
) -> Result<bool, WorkerError> {
    loop {
        if radar.has_frames()? || imu.has_frames()? {
            return Ok(true);
        }
        if monotonic_ns() >= until_ns {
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
    let scratch = R::scratch(radar_config).map_err(|error| WorkerError::RawLayout {
        path: settings.radar_cfg.clone(),
        source: error,
    })?;
    let frame_period_s = radar_config.derived().frame_period_s;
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
        queue: ImuQueue::new(settings.imu_queue_capacity),
        pending: None,
        pending_since: Instant::now(),
        imu_watch: ImuWatch::new(
            Duration::from_millis(settings.imu_timeout_ms),
            Duration::from_millis(settings.max_frame_hold_ms),
            Instant::now(),
        ),
        imu_timeout_ms: settings.imu_timeout_ms,
        origin_ns: options.clock_origin_ns,
        frame_period_ns: to_ns(frame_period_s),
        summary: WorkerSummary::default(),
        last_published_ns: None,
        imu_silence_changed: false,
    };
    let spin_ns = settings.spin_us * 1_000;
    let wake_before_ns = settings.wake_before_us * 1_000;
    let radar_deadline = Duration::from_secs_f64(frame_period_s * 1.5);
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(WorkerError::WaitSetCreate)?;
    // The radar deadline is kept here, from the frames processed, not
    // with a WaitSet deadline: a frame taken by polling, or whose wake-up
    // was cleared in a turn woken by the IMU, never reaches the WaitSet,
    // whose deadline would then fire although frames keep coming.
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
    let mut radar_silent = false;
    let mut last_frame_at = Instant::now();
    while !options.shutdown.is_requested()
        && (options.max_frames == 0 || path.summary.frames_processed < options.max_frames)
    {
        let before_wait = allocations_on_this_thread();
        let now_ns = monotonic_ns();
        let radar_event = settings.wait_strategy == WaitStrategy::RadarEvent;
        let polled = radar_event
            || (settings.wait_strategy == WaitStrategy::SpinThenBlock
                && poll_for_input(&radar, &imu, now_ns + spin_ns)?);
        // Wake at the radar deadline at the latest (once per silence).
        let deadline_left = if radar_silent {
            POLL_INTERVAL
        } else {
            radar_deadline
                .saturating_sub(last_frame_at.elapsed())
                .max(Duration::from_millis(1))
        };
        if radar_event {
            let timeout = path.sleep_limit(Instant::now()).min(deadline_left);
            if path.pending.is_some() {
                imu.wait(timeout)?;
            } else {
                radar.wait(timeout)?;
            }
        }
        // Time-triggered: block at most until shortly before the next
        // frame is due, then poll for it.
        let wake_ns = match (settings.wait_strategy, path.next_frame_due_ns()) {
            (WaitStrategy::TimeTriggered, Some(due_ns))
                if due_ns.saturating_add(spin_ns) > now_ns =>
            {
                Some((
                    due_ns.saturating_sub(wake_before_ns),
                    due_ns.saturating_add(spin_ns),
                ))
            }
            _ => None,
        };
        if !polled {
            let mut timeout = path.sleep_limit(Instant::now()).min(deadline_left);
            if let Some((wake_at_ns, _)) = wake_ns {
                timeout = timeout.min(Duration::from_nanos(wake_at_ns.saturating_sub(now_ns)));
            }
            let mut woke = false;
            waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        woke = true;
                        CallbackProgression::Continue
                    },
                    timeout,
                )
                .map_err(WorkerError::WaitSetRun)?;
            if let (false, Some((wake_at_ns, poll_until_ns))) = (woke, wake_ns) {
                if monotonic_ns() >= wake_at_ns {
                    poll_for_input(&radar, &imu, poll_until_ns)?;
                }
            }
        }
        let waitset_allocations = allocations_on_this_thread() - before_wait;
        let turn_start = allocations_on_this_thread();
        let frames_before = path.summary.frames_processed;
        let snapshots_before = path.summary.state_snapshots;
        radar.clear_wakeups()?;
        imu.clear_wakeups()?;
        path.take_state_requests(&state_requests)?;
        path.take_imu(&imu)?;
        path.run_ready_frames(&radar)?;
        if path.summary.frames_processed > frames_before || path.pending.is_some() {
            last_frame_at = Instant::now();
        }
        let missed_deadline = last_frame_at.elapsed() >= radar_deadline;
        if missed_deadline && path.summary.frames_processed == frames_before {
            if !radar_silent {
                path.summary.radar_deadline_misses += 1;
                tracing::warn!(
                    deadline_ms = radar_deadline.as_millis() as u64,
                    "no radar frame within the deadline"
                );
            }
            radar_silent = true;
        } else if path.summary.frames_processed > frames_before {
            radar_silent = false;
        }
        let turn_allocations = allocations_on_this_thread() - turn_start;
        account_allocations(
            &mut path.summary,
            path.events.allocations_per_publish(),
            (frames_before, snapshots_before),
            turn_allocations,
            waitset_allocations,
        );
        if path.imu_silence_changed {
            path.imu_silence_changed = false;
            report_imu_silence(&path);
        }
    }
    path.summary.radar_frames_lost = radar.frames_lost();
    path.summary.imu_samples_lost = imu.frames_lost();
    path.summary.datagrams_rejected = radar.datagrams_rejected() + imu.datagrams_rejected();
    path.summary.imu_fed_early = path.queue.fed_early();
    Ok(path.summary)
}
