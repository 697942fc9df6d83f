//! Latency percentiles over one report window, in HdrHistograms allocated
//! at start-up (recording and reading them allocates nothing).

use dimrad_ipc::events::{LatencyStats, HOP_COUNT};
use hdrhistogram::Histogram;

/// Largest latency tracked, ns (longer ones saturate): 60 s.
const MAX_TRACKED_NS: u64 = 60_000_000_000;
/// Significant decimal digits of the histograms (0.1 % resolution).
const SIGNIFICANT_DIGITS: u8 = 3;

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
    hops: [Histogram<u64>; HOP_COUNT],
    end_to_end: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    // The bounds are constants within hdrhistogram's limits.
    Histogram::new_with_bounds(1, MAX_TRACKED_NS, SIGNIFICANT_DIGITS)
        .expect("constant histogram bounds are valid")
}

fn stats(histogram: &Histogram<u64>) -> LatencyStats {
    if histogram.is_empty() {
        return LatencyStats::default();
    }
    LatencyStats {
        count: histogram.len(),
        p50_ns: histogram.value_at_quantile(0.5),
        p99_ns: histogram.value_at_quantile(0.99),
        p999_ns: histogram.value_at_quantile(0.999),
        max_ns: histogram.max(),
    }
}

impl LatencyWindow {
    /// Empty histograms.
    pub(crate) fn new() -> Self {
        Self {
            hops: core::array::from_fn(|_| histogram()),
            end_to_end: histogram(),
        }
    }

    /// Records hop `hop`'s latency.
    pub(crate) fn record_hop(&mut self, hop: usize, latency_ns: u64) {
        self.hops[hop].saturating_record(latency_ns.max(1));
    }

    /// Records an end-to-end latency.
    pub(crate) fn record_end_to_end(&mut self, latency_ns: u64) {
        self.end_to_end.saturating_record(latency_ns.max(1));
    }

    /// The window's percentiles; starts the next window.
    pub(crate) fn take(&mut self) -> WindowStats {
        let result = WindowStats {
            hops: core::array::from_fn(|hop| stats(&self.hops[hop])),
            end_to_end: stats(&self.end_to_end),
        };
        self.hops.iter_mut().for_each(Histogram::reset);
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
