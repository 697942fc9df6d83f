//! Latency histograms allocated before a measurement starts (recording
//! allocates nothing) and their percentiles in µs for the table and JSON.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Largest latency tracked, ns (longer ones saturate): 60 s, as the
/// deadline monitor's.
const MAX_TRACKED_NS: u64 = 60_000_000_000;
/// Significant decimal digits (0.1 % resolution).
const SIGNIFICANT_DIGITS: u8 = 3;

/// The latencies of one quantity (a hop, end to end, a reference hop).
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    histogram: Histogram<u64>,
}

impl LatencyHistogram {
    /// An empty histogram, 1 ns – 60 s at 3 significant digits.
    pub fn new() -> Self {
        Self {
            // The bounds are constants within hdrhistogram's limits.
            histogram: Histogram::new_with_bounds(1, MAX_TRACKED_NS, SIGNIFICANT_DIGITS)
                .expect("constant histogram bounds are valid"),
        }
    }

    /// Records one latency.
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

    /// The percentiles (all zero when nothing was recorded).
    pub fn stats(&self) -> LatencyStatsUs {
        let us = |ns: u64| ns as f64 / 1e3;
        if self.histogram.is_empty() {
            return LatencyStatsUs::default();
        }
        LatencyStatsUs {
            count: self.histogram.len(),
            p50_us: us(self.histogram.value_at_quantile(0.5)),
            p99_us: us(self.histogram.value_at_quantile(0.99)),
            p999_us: us(self.histogram.value_at_quantile(0.999)),
            max_us: us(self.histogram.max()),
        }
    }

    /// The distribution as (latency µs, cumulative fraction) points at
    /// `points` evenly spaced quantiles, for a CDF plot.
    pub fn cdf_us(&self, points: usize) -> Vec<(f64, f64)> {
        if self.histogram.is_empty() {
            return Vec::new();
        }
        (0..=points)
            .map(|i| {
                let quantile = i as f64 / points as f64;
                let value_ns = self.histogram.value_at_quantile(quantile);
                (value_ns.max(1) as f64 / 1e3, quantile)
            })
            .collect()
    }
}

/// Percentiles of one quantity, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatencyStatsUs {
    /// Samples recorded.
    pub count: u64,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_in_microseconds() {
        let mut histogram = LatencyHistogram::new();
        assert_eq!(histogram.stats(), LatencyStatsUs::default());
        for latency_us in 1..=1000u64 {
            histogram.record_ns(latency_us * 1000);
        }
        let stats = histogram.stats();
        assert_eq!(stats.count, 1000);
        assert!((stats.p50_us - 500.0).abs() < 1.0, "{stats:?}");
        assert!((stats.p99_us - 990.0).abs() < 1.0, "{stats:?}");
        assert!((stats.max_us - 1000.0).abs() < 1.0, "{stats:?}");
        let cdf = histogram.cdf_us(10);
        assert_eq!(cdf.len(), 11);
        assert!(cdf.windows(2).all(|pair| pair[0].0 <= pair[1].0));
    }
}
