//! When a radar frame stops waiting for the IMU: the rules, apart from the
//! loop that applies them, with the clock passed in (so that they are
//! tested without processes or sleeps).
//!
//! A frame runs as soon as an IMU sample of its time or later has arrived.
//! Otherwise it waits, and runs without one:
//! - once the IMU has been silent for `imu_timeout` (counted from the later
//!   of the last sample's arrival and the frame's): the IMU is then
//!   *silent*, and every later frame runs at once, on time, with its IMU
//!   fault, until a sample arrives again. Before the first sample the
//!   IMU reader may still be starting (it may come up a little after the
//!   radar reader): the first frames wait up to `max_hold` for it, and
//!   only then is a never-heard IMU silent;
//! - or once the frame has been held for `max_hold` (an IMU that sends, but
//!   lags behind the radar).

use core::time::Duration;

use crate::clock::MonoTime;

/// What to do with the pending frame now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ImuDecision {
    /// Keep waiting for the IMU.
    Wait,
    /// Run the frame; `waited_for_imu` says whether a sample of its time
    /// or later had arrived.
    Run {
        /// An IMU sample of the frame's time or later had arrived.
        waited_for_imu: bool,
    },
}

/// The IMU's silence as the worker sees it.
#[derive(Debug, Clone)]
pub(crate) struct ImuWatch {
    imu_timeout: Duration,
    max_hold: Duration,
    /// When the last IMU sample arrived (the worker's start before any).
    last_sample_at: MonoTime,
    /// Some sample has arrived since the start.
    heard: bool,
    /// No sample arrived for `imu_timeout`: frames run without waiting.
    silent: bool,
}

impl ImuWatch {
    /// A watch started at `now` (the worker's start-up).
    pub(crate) fn new(imu_timeout: Duration, max_hold: Duration, now: MonoTime) -> Self {
        Self {
            imu_timeout,
            max_hold,
            last_sample_at: now,
            heard: false,
            silent: false,
        }
    }

    /// Whether the IMU counts as silent.
    pub(crate) fn is_silent(&self) -> bool {
        self.silent
    }

    /// An IMU sample arrived at `now`; true if it ended a silence.
    pub(crate) fn on_sample(&mut self, now: MonoTime) -> bool {
        self.last_sample_at = now;
        self.heard = true;
        core::mem::replace(&mut self.silent, false)
    }

    /// Since when the frame pending since `pending_since` has gone without
    /// a sample.
    fn silence_start(&self, pending_since: MonoTime) -> MonoTime {
        // Counting from the frame's arrival too gives every frame the
        // timeout to get its sample: a reader that paces its samples by the
        // worker's own events (an unpaced replay) sends them only after the
        // previous frame's event, however long ago its last sample came.
        self.last_sample_at.max(pending_since)
    }

    /// How long a silence lasts before the IMU counts as silent: the
    /// timeout, or the hold limit before the first sample (start-up).
    fn silence_limit(&self) -> Duration {
        if self.heard {
            self.imu_timeout
        } else {
            self.max_hold
        }
    }

    /// The decision for a frame pending since `pending_since`;
    /// `imu_reached` says whether an IMU sample of its time or later has
    /// arrived. Marks the IMU silent when its timeout has passed (see
    /// [`ImuWatch::is_silent`]).
    pub(crate) fn decide(
        &mut self,
        imu_reached: bool,
        pending_since: MonoTime,
        now: MonoTime,
    ) -> ImuDecision {
        if imu_reached {
            return ImuDecision::Run {
                waited_for_imu: true,
            };
        }
        if !self.silent
            && now.saturating_duration_since(self.silence_start(pending_since))
                >= self.silence_limit()
        {
            self.silent = true;
        }
        let held_too_long = now.saturating_duration_since(pending_since) >= self.max_hold;
        if self.silent || held_too_long {
            ImuDecision::Run {
                waited_for_imu: false,
            }
        } else {
            ImuDecision::Wait
        }
    }

    /// How long a frame pending since `pending_since` may still wait at
    /// `now` before [`ImuWatch::decide`] runs it.
    pub(crate) fn wait_left(&self, pending_since: MonoTime, now: MonoTime) -> Duration {
        if self.silent {
            return Duration::ZERO;
        }
        let hold_left = self
            .max_hold
            .saturating_sub(now.saturating_duration_since(pending_since));
        let silence_left = self
            .silence_limit()
            .saturating_sub(now.saturating_duration_since(self.silence_start(pending_since)));
        hold_left.min(silence_left)
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// The worker's start in these tests.
    const START: MonoTime = MonoTime::from_ns(1_000_000_000);
    const TIMEOUT: Duration = Duration::from_millis(50);
    const HOLD: Duration = Duration::from_millis(300);
    const RUN_WITHOUT_IMU: ImuDecision = ImuDecision::Run {
        waited_for_imu: false,
    };

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn a_frame_runs_once_its_imu_sample_is_there() {
        let start = START;
        let mut watch = ImuWatch::new(TIMEOUT, HOLD, start);
        assert_eq!(
            watch.decide(true, start, start),
            ImuDecision::Run {
                waited_for_imu: true
            }
        );
        assert!(!watch.is_silent());
    }

    #[test]
    fn an_imu_that_never_sent_holds_only_the_first_frame_for_the_hold_limit() {
        let start = START;
        let mut watch = ImuWatch::new(TIMEOUT, HOLD, start);
        // The first frame arrives 1 s after start-up, and waits the hold
        // limit for an IMU reader that may still be starting.
        let first = start + ms(1000);
        assert_eq!(
            watch.decide(false, first, first + ms(299)),
            ImuDecision::Wait
        );
        assert_eq!(watch.wait_left(first, first + ms(299)), ms(1));
        assert_eq!(watch.decide(false, first, first + ms(300)), RUN_WITHOUT_IMU);
        assert!(watch.is_silent());
        // Every later frame runs at once, not after the hold limit.
        for k in 1..20 {
            let arrival = first + ms(100 * k);
            assert_eq!(watch.wait_left(arrival, arrival), Duration::ZERO);
            assert_eq!(watch.decide(false, arrival, arrival), RUN_WITHOUT_IMU);
        }
    }

    #[test]
    fn a_stalled_imu_costs_one_timeout_and_a_resumed_one_is_waited_for_again() {
        let start = START;
        let mut watch = ImuWatch::new(TIMEOUT, HOLD, start);
        assert!(!watch.on_sample(start + ms(10)));
        // The IMU stops; the next frame waits the timeout, the others none.
        let frame = start + ms(100);
        assert_eq!(
            watch.decide(false, frame, frame + ms(20)),
            ImuDecision::Wait
        );
        assert_eq!(watch.decide(false, frame, frame + ms(50)), RUN_WITHOUT_IMU);
        let next = frame + ms(100);
        assert_eq!(watch.decide(false, next, next), RUN_WITHOUT_IMU);
        // A sample ends the silence: frames wait for the IMU again.
        assert!(watch.on_sample(next + ms(30)));
        assert!(!watch.is_silent());
        let after = next + ms(100);
        assert_eq!(
            watch.decide(false, after, after + ms(10)),
            ImuDecision::Wait
        );
    }

    #[test]
    fn an_imu_that_sends_but_lags_holds_a_frame_at_most_the_hold_limit() {
        let start = START;
        let mut watch = ImuWatch::new(TIMEOUT, HOLD, start);
        let frame = start;
        let mut now = frame;
        // Samples every 10 ms, none of the frame's time yet.
        while now < frame + HOLD {
            watch.on_sample(now);
            assert_eq!(watch.decide(false, frame, now), ImuDecision::Wait);
            now += ms(10);
        }
        watch.on_sample(now);
        assert_eq!(watch.decide(false, frame, now), RUN_WITHOUT_IMU);
        assert!(!watch.is_silent());
    }

    proptest! {
        /// Whatever the arrival times, a frame never waits longer than
        /// the hold limit, never longer than the timeout after the IMU's
        /// last sample and its own arrival, and runs at once when its
        /// sample is there or the IMU is known to be silent.
        #[test]
        fn no_frame_waits_beyond_its_limits(
            sample_gaps_ms in proptest::collection::vec(0u64..120, 0..30),
            frame_at_ms in 0u64..2000,
            look_at_ms in 0u64..400,
            reached in any::<bool>(),
        ) {
            let start = START;
            let mut watch = ImuWatch::new(TIMEOUT, HOLD, start);
            let mut t = start;
            let mut heard = false;
            for gap in sample_gaps_ms {
                t += ms(gap);
                if t <= start + ms(frame_at_ms) {
                    watch.on_sample(t);
                    heard = true;
                }
            }
            let frame = start + ms(frame_at_ms);
            let now = frame + ms(look_at_ms);
            let silent_before = watch.is_silent();
            let last = watch.last_sample_at.max(frame);
            let limit = if heard { TIMEOUT } else { HOLD };
            let decision = watch.decide(reached, frame, now);
            if reached {
                prop_assert_eq!(decision, ImuDecision::Run { waited_for_imu: true });
            } else if silent_before
                || look_at_ms >= 300
                || now.saturating_duration_since(last) >= limit
            {
                prop_assert_eq!(decision, RUN_WITHOUT_IMU);
            } else {
                prop_assert_eq!(decision, ImuDecision::Wait);
                prop_assert!(watch.wait_left(frame, now) > Duration::ZERO);
            }
        }
    }
}
