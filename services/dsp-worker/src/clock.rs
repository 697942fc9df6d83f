//! The one clock of the worker's scheduling: CLOCK_MONOTONIC, the clock of
//! every process's latency trace (so a reader's publication stamp and the
//! worker's own time compare directly). [`Clock`] is how the loop reads
//! it; the scheduling (`crate::schedule`) is given the time, so that tests
//! drive it with a clock of their own.

use core::ops::{Add, AddAssign};
use core::time::Duration;

use dimrad_ipc::trace::monotonic_ns;

/// A point on CLOCK_MONOTONIC, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct MonoTime(u64);

impl MonoTime {
    /// The time `ns` nanoseconds after the clock's origin.
    pub(crate) const fn from_ns(ns: u64) -> Self {
        Self(ns)
    }

    /// How long after `earlier` this is (zero if it is not later).
    pub(crate) fn saturating_duration_since(self, earlier: Self) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// This time minus `duration` (the clock's origin at the earliest).
    pub(crate) fn saturating_sub(self, duration: Duration) -> Self {
        Self(self.0.saturating_sub(duration_ns(duration)))
    }
}

fn duration_ns(duration: Duration) -> u64 {
    u64::try_from(duration.as_nanos()).unwrap_or(u64::MAX)
}

impl Add<Duration> for MonoTime {
    type Output = Self;

    fn add(self, duration: Duration) -> Self {
        Self(self.0.saturating_add(duration_ns(duration)))
    }
}

impl AddAssign<Duration> for MonoTime {
    fn add_assign(&mut self, duration: Duration) {
        *self = *self + duration;
    }
}

/// Where the loop reads the time.
pub(crate) trait Clock {
    /// The time now.
    fn now(&self) -> MonoTime;
}

/// The system's CLOCK_MONOTONIC.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> MonoTime {
        MonoTime::from_ns(monotonic_ns())
    }
}
