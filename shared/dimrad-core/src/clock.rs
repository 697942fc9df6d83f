//! The one time base of live runs and replays: times travel between the
//! processes as integer nanoseconds on the sensor clock, and the chain sees
//! them as seconds since the clock origin. A replay rounds its recording's
//! times through the same nanoseconds, so that the live worker and an
//! offline replay (`dimrad_pipeline::replay`) hand the chain bit-identical
//! times.
//!
//! ```
//! use dimrad_core::clock::{quantize_s, seconds, to_ns};
//!
//! assert_eq!(to_ns(0.3), 300_000_000);
//! assert_eq!(seconds(300_000_000), 0.3);
//! // 3 × 0.1 is not 0.3 in binary; through the clock it is.
//! assert_eq!(quantize_s(3.0 * 0.1), 0.3);
//! assert_eq!(to_ns(-1.0), 0);
//! ```

/// Seconds since the clock origin to whole nanoseconds (negative times,
/// which no recording has, clamp to 0): what the readers publish.
pub fn to_ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// Nanoseconds since the clock origin to seconds (correctly rounded, so a
/// time written with at most nine decimals comes back as written).
pub fn seconds(t_ns: u64) -> f64 {
    t_ns as f64 / 1e9
}

/// A time as the live system sees it after its trip through nanoseconds.
pub fn quantize_s(t_s: f64) -> f64 {
    seconds(to_ns(t_s))
}
