//! The latency histograms' figures in µs for the table, the JSON and the
//! plot (the histograms are dimrad-runtime's, allocated before a
//! measurement starts).

use dimrad_ipc::events::LatencyStats;
use dimrad_runtime::latency::LatencyHistogram;
use serde::Serialize;

/// A histogram's figures in µs, for the table, the JSON and the plot.
pub trait InMicroseconds {
    /// The percentiles (all zero when nothing was recorded).
    fn stats_us(&self) -> LatencyStatsUs;

    /// The distribution as (latency µs, cumulative fraction) points at
    /// `points` evenly spaced quantiles, for a CDF plot.
    fn cdf_us(&self, points: usize) -> Vec<(f64, f64)>;
}

impl InMicroseconds for LatencyHistogram {
    fn stats_us(&self) -> LatencyStatsUs {
        LatencyStatsUs::from(self.stats())
    }

    fn cdf_us(&self, points: usize) -> Vec<(f64, f64)> {
        if self.is_empty() {
            return Vec::new();
        }
        (0..=points)
            .map(|i| {
                let quantile = i as f64 / points as f64;
                (self.quantile_ns(quantile).max(1) as f64 / 1e3, quantile)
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

impl From<LatencyStats> for LatencyStatsUs {
    fn from(stats: LatencyStats) -> Self {
        let us = |ns: u64| ns as f64 / 1e3;
        Self {
            count: stats.count,
            p50_us: us(stats.p50_ns),
            p99_us: us(stats.p99_ns),
            p999_us: us(stats.p999_ns),
            max_us: us(stats.max_ns),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_in_microseconds() {
        let mut histogram = LatencyHistogram::new();
        assert_eq!(histogram.stats_us(), LatencyStatsUs::default());
        for latency_us in 1..=1000u64 {
            histogram.record_ns(latency_us * 1000);
        }
        let stats = histogram.stats_us();
        assert_eq!(stats.count, 1000);
        assert!((stats.p50_us - 500.0).abs() < 1.0, "{stats:?}");
        assert!((stats.p99_us - 990.0).abs() < 1.0, "{stats:?}");
        assert!((stats.max_us - 1000.0).abs() < 1.0, "{stats:?}");
        let cdf = histogram.cdf_us(10);
        assert_eq!(cdf.len(), 11);
        assert!(cdf.windows(2).all(|pair| pair[0].0 <= pair[1].0));
    }
}
