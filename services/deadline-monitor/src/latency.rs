//! Latency percentiles over one report window, in histograms allocated at
//! start-up (recording and reading them allocates nothing).

use dimrad_ipc::events::{LatencyStats, HOP_COUNT};
use dimrad_runtime::latency::LatencyHistogram;

/// The percentiles of one window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WindowStats {
    /// Per hop, in trace order.
    pub hops: [LatencyStats; HOP_COUNT],
    /// End to end.
    pub end_to_end: LatencyStats,
}

/// One histogram per hop and one end to end.
pub(crate) struct LatencyWindow {
    hops: [LatencyHistogram; HOP_COUNT],
    end_to_end: LatencyHistogram,
}

impl LatencyWindow {
    /// Empty histograms.
    pub(crate) fn new() -> Self {
        Self {
            hops: core::array::from_fn(|_| LatencyHistogram::new()),
            end_to_end: LatencyHistogram::new(),
        }
    }

    /// Records hop `hop`'s latency.
    pub(crate) fn record_hop(&mut self, hop: usize, latency_ns: u64) {
        self.hops[hop].record_ns(latency_ns);
    }

    /// Records an end-to-end latency.
    pub(crate) fn record_end_to_end(&mut self, latency_ns: u64) {
        self.end_to_end.record_ns(latency_ns);
    }

    /// The window's percentiles; starts the next window.
    pub(crate) fn take(&mut self) -> WindowStats {
        let result = WindowStats {
            hops: core::array::from_fn(|hop| self.hops[hop].stats()),
            end_to_end: self.end_to_end.stats(),
        };
        self.hops.iter_mut().for_each(LatencyHistogram::reset);
        self.end_to_end.reset();
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_window_and_a_fresh_start() {
        let mut window = LatencyWindow::new();
        for latency_us in 1..=1000u64 {
            window.record_end_to_end(latency_us * 1000);
            window.record_hop(2, latency_us * 10);
        }
        let stats = window.take();
        let e2e = stats.end_to_end;
        assert_eq!(e2e.count, 1000);
        assert!((e2e.p50_ns as f64 - 500_000.0).abs() < 1000.0, "{e2e:?}");
        assert!((e2e.p99_ns as f64 - 990_000.0).abs() < 1000.0, "{e2e:?}");
        assert!(e2e.max_ns >= 1_000_000 && e2e.max_ns < 1_001_000);
        assert_eq!(stats.hops[0], LatencyStats::default());
        assert_eq!(window.take().end_to_end.count, 0);
    }
}
