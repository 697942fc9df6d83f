//! The one latency histogram of the deadline monitor and the bench: an
//! HdrHistogram of 1 ns – 60 s at 3 significant digits (0.1 %), allocated
//! when it is made, so that recording, reading and resetting it allocate
//! nothing; longer latencies saturate.

use dimrad_ipc::events::LatencyStats;
use hdrhistogram::Histogram;

/// Largest latency tracked, ns (longer ones saturate): 60 s.
const MAX_TRACKED_NS: u64 = 60_000_000_000;
/// Significant decimal digits (0.1 % resolution).
const SIGNIFICANT_DIGITS: u8 = 3;

/// The latencies of one quantity (a hop, end to end, a wake-up).
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    histogram: Histogram<u64>,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Self {
            // The bounds are constants within hdrhistogram's limits.
            histogram: Histogram::new_with_bounds(1, MAX_TRACKED_NS, SIGNIFICANT_DIGITS)
                .expect("constant histogram bounds are valid"),
        }
    }

    /// Records one latency (0 counts as 1 ns).
    pub fn record_ns(&mut self, latency_ns: u64) {
        self.histogram.saturating_record(latency_ns.max(1));
    }

    /// Adds every latency `other` recorded.
    pub fn merge(&mut self, other: &Self) {
        // Both have the same constant bounds, so no value is out of range.
        self.histogram
            .add(&other.histogram)
            .expect("histograms of the same bounds merge");
    }

    /// Forgets every latency (a new window).
    pub fn reset(&mut self) {
        self.histogram.reset();
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.histogram.is_empty()
    }

    /// The latency at `quantile` (0 … 1), ns; 0 when empty.
    pub fn quantile_ns(&self, quantile: f64) -> u64 {
        self.histogram.value_at_quantile(quantile)
    }

    /// Count, median, 99th and 99.9th percentile and maximum (all zero
    /// when nothing was recorded).
    pub fn stats(&self) -> LatencyStats {
        if self.histogram.is_empty() {
            return LatencyStats::default();
        }
        LatencyStats {
            count: self.histogram.len(),
            p50_ns: self.quantile_ns(0.5),
            p99_ns: self.quantile_ns(0.99),
            p999_ns: self.quantile_ns(0.999),
            max_ns: self.histogram.max(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_merge_and_reset() {
        let mut histogram = LatencyHistogram::new();
        assert_eq!(histogram.stats(), LatencyStats::default());
        for latency_us in 1..=1000u64 {
            histogram.record_ns(latency_us * 1000);
        }
        let stats = histogram.stats();
        assert_eq!(stats.count, 1000);
        assert!(
            (stats.p50_ns as f64 - 500_000.0).abs() < 1000.0,
            "{stats:?}"
        );
        assert!(
            (stats.p99_ns as f64 - 990_000.0).abs() < 1000.0,
            "{stats:?}"
        );
        assert!(stats.max_ns >= 1_000_000 && stats.max_ns < 1_001_000);
        let mut merged = LatencyHistogram::new();
        merged.record_ns(0);
        merged.merge(&histogram);
        assert_eq!(merged.stats().count, 1001);
        merged.reset();
        assert!(merged.is_empty());
        assert_eq!(merged.stats(), LatencyStats::default());
    }
}
