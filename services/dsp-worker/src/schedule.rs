//! The worker's scheduling as a state machine, apart from iceoryx2: which
//! radar frame runs next, which IMU samples it sees, when it stops waiting
//! for the IMU, when the radar counts as silent, and how long the loop may
//! block. Every call is given the time ([`MonoTime`]), so that tests drive
//! it with a clock of their own; the loop in `crate::worker` does the I/O.
//!
//! The rule of `dimrad_pipeline::replay` holds live: a frame acquired at t
//! sees exactly the IMU samples with t_s ≤ t, whatever the order in which
//! frames and samples arrive (as long as the IMU queue does not overflow
//! and the frame waited for its IMU; `crate::imu_watch` says how long).

use core::time::Duration;

use crate::clock::MonoTime;
use crate::imu_queue::{ImuQueue, ImuSink, QueuedSample};
use crate::imu_watch::{ImuDecision, ImuWatch};
use crate::settings::WaitStrategy;

/// The longest a wait blocks, so that a shutdown request is seen.
pub(crate) const POLL_INTERVAL: Duration = Duration::from_millis(100);
/// The shortest wait while a frame is pending (no busy loop).
const MIN_WAIT: Duration = Duration::from_millis(1);

/// What the schedule is built from (`[dsp_worker]` and the radar
/// configuration).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScheduleSettings {
    /// How the loop waits between frames.
    pub(crate) strategy: WaitStrategy,
    /// `time-triggered`: how long past the expected frame it polls.
    pub(crate) spin: Duration,
    /// `time-triggered`: how long before the expected frame it wakes.
    pub(crate) wake_before: Duration,
    /// The radar's frame period.
    pub(crate) frame_period: Duration,
    /// The IMU's silence limit.
    pub(crate) imu_timeout: Duration,
    /// The longest a frame waits for the IMU.
    pub(crate) max_hold: Duration,
    /// IMU samples kept for frames not yet arrived.
    pub(crate) imu_queue_capacity: usize,
}

impl ScheduleSettings {
    /// How long the radar may be silent before a frame is late: 1.5
    /// frame periods.
    pub(crate) fn radar_deadline(&self) -> Duration {
        self.frame_period * 3 / 2
    }
}

/// A frame the schedule has released: its IMU samples are in the sink.
#[derive(Debug)]
pub(crate) struct ReadyFrame<F> {
    /// The frame as it arrived.
    pub(crate) frame: F,
    /// Its acquisition time on the chain's clock, s.
    pub(crate) t_s: f64,
    /// An IMU sample of its time or later had arrived (otherwise the IMU
    /// was silent or the hold limit was reached).
    pub(crate) waited_for_imu: bool,
}

/// When `time-triggered` polls instead of blocking.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PollWindow {
    /// Poll from here (`wake_before` before the expected frame) ...
    pub(crate) from: MonoTime,
    /// ... until a frame or sample is there, or here (`spin` after it).
    pub(crate) until: MonoTime,
}

/// How the loop waits before its next turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WaitPlan {
    /// Block for a frame or sample at most this long.
    pub(crate) block_for: Duration,
    /// If the block timed out at or after `from`, poll in this window.
    pub(crate) poll: Option<PollWindow>,
}

/// The IMU's silence began or ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ImuSilence {
    /// No sample for the timeout: frames run without waiting for it.
    Began,
    /// A sample arrived again: frames wait for it again.
    Ended,
}

/// What a turn of the loop brought that the log should tell.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct TurnReport {
    /// The radar's deadline passed without a frame (once per silence).
    pub(crate) radar_deadline_missed: bool,
    /// The IMU's silence changed in this turn.
    pub(crate) imu_silence: Option<ImuSilence>,
}

#[derive(Debug)]
struct Pending<F> {
    frame: F,
    t_s: f64,
    since: MonoTime,
}

/// The worker's scheduling; `F` is the radar frame as the loop holds it.
#[derive(Debug)]
pub(crate) struct Schedule<F> {
    settings: ScheduleSettings,
    queue: ImuQueue,
    imu_watch: ImuWatch,
    pending: Option<Pending<F>>,
    /// When the reader published the last frame released: the next is
    /// expected one period later.
    last_published: Option<MonoTime>,
    /// The last turn that released a frame or held one.
    last_frame_at: MonoTime,
    /// The radar missed its deadline and no frame has come since.
    radar_silent: bool,
    /// A frame was released in this turn.
    released_in_turn: bool,
    /// The IMU's silence began or ended in this turn.
    imu_silence_changed: bool,
    radar_deadline_misses: u64,
}

impl<F> Schedule<F> {
    /// A schedule started at `now` (the worker's start-up); its IMU queue
    /// is reserved here.
    pub(crate) fn new(settings: ScheduleSettings, now: MonoTime) -> Self {
        Self {
            settings,
            queue: ImuQueue::new(settings.imu_queue_capacity),
            imu_watch: ImuWatch::new(settings.imu_timeout, settings.max_hold, now),
            pending: None,
            last_published: None,
            last_frame_at: now,
            radar_silent: false,
            released_in_turn: false,
            imu_silence_changed: false,
            radar_deadline_misses: 0,
        }
    }

    /// An IMU sample arrived at `now`. It waits for the frame it belongs
    /// to; when the queue is full the oldest goes to `sink` early.
    pub(crate) fn on_imu_sample(
        &mut self,
        sample: QueuedSample,
        now: MonoTime,
        sink: &mut impl ImuSink,
    ) {
        self.queue.push(sample, sink);
        if self.imu_watch.on_sample(now) {
            self.imu_silence_changed = true;
        }
    }

    /// Whether the loop should take the next radar frame (none is held).
    pub(crate) fn wants_frame(&self) -> bool {
        self.pending.is_none()
    }

    /// The loop took `frame`, acquired at `t_s`, at `now`; call only when
    /// [`Schedule::wants_frame`].
    pub(crate) fn on_frame(&mut self, frame: F, t_s: f64, now: MonoTime) {
        debug_assert!(self.pending.is_none(), "a frame is already held");
        self.pending = Some(Pending {
            frame,
            t_s,
            since: now,
        });
    }

    /// The held frame if it may run at `now`, after handing `sink` every
    /// IMU sample it may see (those with t_s ≤ its t).
    pub(crate) fn next_frame(
        &mut self,
        now: MonoTime,
        sink: &mut impl ImuSink,
    ) -> Option<ReadyFrame<F>> {
        let pending = self.pending.as_ref()?;
        let imu_reached = self.queue.has_reached(pending.t_s);
        let was_silent = self.imu_watch.is_silent();
        let ImuDecision::Run { waited_for_imu } =
            self.imu_watch.decide(imu_reached, pending.since, now)
        else {
            return None;
        };
        if self.imu_watch.is_silent() != was_silent {
            self.imu_silence_changed = true;
        }
        let Pending { frame, t_s, .. } = self.pending.take()?;
        self.queue.feed_until(t_s, sink);
        self.released_in_turn = true;
        Some(ReadyFrame {
            frame,
            t_s,
            waited_for_imu,
        })
    }

    /// The reader published the frame just released at `published`: the
    /// next is expected one frame period later (`time-triggered`).
    pub(crate) fn on_reader_published(&mut self, published: MonoTime) {
        self.last_published = Some(published);
    }

    /// When the next frame of the periodic radar should arrive, if a frame
    /// has been seen and none is held.
    fn next_frame_due(&self) -> Option<MonoTime> {
        if self.pending.is_some() {
            return None;
        }
        self.last_published
            .map(|published| published + self.settings.frame_period)
    }

    /// How the loop waits at `now`: until the held frame must run, the
    /// radar's deadline, and (`time-triggered`) shortly before the next
    /// frame is due, whichever is first, and never beyond
    /// [`POLL_INTERVAL`].
    pub(crate) fn plan_wait(&self, now: MonoTime) -> WaitPlan {
        let frame_limit = match &self.pending {
            Some(pending) => self
                .imu_watch
                .wait_left(pending.since, now)
                .clamp(MIN_WAIT, POLL_INTERVAL),
            None => POLL_INTERVAL,
        };
        // Woken at the radar deadline at the latest, once per silence.
        let deadline_left = if self.radar_silent {
            POLL_INTERVAL
        } else {
            self.settings
                .radar_deadline()
                .saturating_sub(now.saturating_duration_since(self.last_frame_at))
                .max(MIN_WAIT)
        };
        let mut block_for = frame_limit.min(deadline_left);
        let poll = match (self.settings.strategy, self.next_frame_due()) {
            (WaitStrategy::TimeTriggered, Some(due)) if due + self.settings.spin > now => {
                Some(PollWindow {
                    from: due.saturating_sub(self.settings.wake_before),
                    until: due + self.settings.spin,
                })
            }
            _ => None,
        };
        if let Some(window) = poll {
            block_for = block_for.min(window.from.saturating_duration_since(now));
        }
        WaitPlan { block_for, poll }
    }

    /// Ends a turn of the loop at `now`: keeps the radar's deadline and
    /// says what the log should tell.
    pub(crate) fn end_turn(&mut self, now: MonoTime) -> TurnReport {
        let released = core::mem::replace(&mut self.released_in_turn, false);
        if released || self.pending.is_some() {
            self.last_frame_at = now;
        }
        let mut report = TurnReport::default();
        let late =
            now.saturating_duration_since(self.last_frame_at) >= self.settings.radar_deadline();
        if late && !released {
            if !self.radar_silent {
                self.radar_deadline_misses += 1;
                report.radar_deadline_missed = true;
            }
            self.radar_silent = true;
        } else if released {
            self.radar_silent = false;
        }
        if core::mem::replace(&mut self.imu_silence_changed, false) {
            report.imu_silence = Some(if self.imu_watch.is_silent() {
                ImuSilence::Began
            } else {
                ImuSilence::Ended
            });
        }
        report
    }

    /// The index and sensor-clock time of the last IMU sample handed to
    /// the sink.
    pub(crate) fn last_imu_fed(&self) -> Option<(u64, u64)> {
        self.queue.last_fed()
    }

    /// IMU samples handed over before their frame (queue full).
    pub(crate) fn imu_fed_early(&self) -> u64 {
        self.queue.fed_early()
    }

    /// Silences of the radar longer than its deadline.
    pub(crate) fn radar_deadline_misses(&self) -> u64 {
        self.radar_deadline_misses
    }
}

#[cfg(test)]
mod tests;
