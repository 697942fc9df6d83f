//! The latency histograms' figures in µs for the table, the JSON and the
//! plot (the histograms are dimrad-runtime's, allocated before a
//! measurement starts).

pub use dimrad_client::view::LatencyStatsUs;
use dimrad_runtime::latency::LatencyHistogram;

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
        LatencyStatsUs::from(&self.stats())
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
