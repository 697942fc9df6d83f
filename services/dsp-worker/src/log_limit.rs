//! Rate-limited logging for the per-frame thread: a fault that repeats on
//! every frame is logged once per [`LOG_INTERVAL`], with the number of its
//! messages left out since the last one, so that it cannot fill the log or
//! slow the frames. Deciding costs a comparison and a count: no
//! allocation, and nothing is formatted unless tracing emits the event.

use core::time::Duration;

use crate::clock::MonoTime;

/// The shortest time between two messages of one kind.
pub(crate) const LOG_INTERVAL: Duration = Duration::from_secs(10);

/// One kind of message: lets the first through, then one per interval,
/// and counts the ones it holds back.
#[derive(Debug, Clone)]
pub(crate) struct LogRateLimit {
    interval: Duration,
    /// When the next message may go out (none yet: at once).
    next_allowed: Option<MonoTime>,
    /// Held back since the last message let through.
    held_back: u64,
    /// Held back since the start.
    held_back_total: u64,
}

impl LogRateLimit {
    /// A limit of one message per `interval`.
    pub(crate) const fn new(interval: Duration) -> Self {
        Self {
            interval,
            next_allowed: None,
            held_back: 0,
            held_back_total: 0,
        }
    }

    /// Whether a message of this kind may be logged at `now`: if so, the
    /// number held back since the last one (to log with it), otherwise
    /// `None` and the message is counted.
    pub(crate) fn admit(&mut self, now: MonoTime) -> Option<u64> {
        if self.next_allowed.is_some_and(|next| now < next) {
            self.held_back += 1;
            self.held_back_total += 1;
            return None;
        }
        self.next_allowed = Some(now + self.interval);
        Some(core::mem::take(&mut self.held_back))
    }

    /// Messages held back since the last one let through (to report when
    /// the worker stops).
    pub(crate) fn held_back(&self) -> u64 {
        self.held_back
    }

    /// Messages held back since the start.
    pub(crate) fn held_back_total(&self) -> u64 {
        self.held_back_total
    }
}

impl Default for LogRateLimit {
    fn default() -> Self {
        Self::new(LOG_INTERVAL)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_message_goes_out_then_one_per_interval_with_the_count_held_back() {
        let start = MonoTime::from_ns(5_000_000_000);
        let mut limit = LogRateLimit::new(Duration::from_secs(10));
        assert_eq!(limit.admit(start), Some(0));
        // A fault on every frame (10 Hz) for 25 s.
        let mut admitted = Vec::new();
        for k in 1..250u64 {
            let now = start + Duration::from_millis(100 * k);
            if let Some(held_back) = limit.admit(now) {
                admitted.push((k, held_back));
            }
        }
        assert_eq!(admitted, [(100, 99), (200, 99)]);
        assert_eq!(limit.held_back(), 49);
        assert_eq!(limit.held_back_total(), 99 + 99 + 49);
        // After a quiet spell the next message goes out at once.
        let later = start + Duration::from_secs(60);
        assert_eq!(limit.admit(later), Some(49));
        assert_eq!(limit.held_back(), 0);
    }
}
