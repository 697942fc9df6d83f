//! Sub-bin peak position from three neighbouring bins.
//!
//! A quadratic through the log magnitudes of the peak bin and its two
//! neighbours: exact for a Gaussian-shaped peak, and within a few hundredths
//! of a bin for the windowed, zero-padded peaks of this chain, so that
//! estimates are not quantised to FFT bins.
//!
//! ```
//! use dimrad_dsp::interp::quadratic_peak;
//!
//! // A parabola in dB with its vertex at +0.25 bin, 3 dB above the centre bin.
//! let at = |x: f32| 10.0 - 2.0 * (x - 0.25) * (x - 0.25);
//! let peak = quadratic_peak(at(-1.0), at(0.0), at(1.0));
//! assert!((peak.offset_bins - 0.25).abs() < 1e-6);
//! assert!((peak.value - 10.0).abs() < 1e-5);
//! ```

/// The interpolated vertex of a peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpolatedPeak {
    /// Offset of the vertex from the centre bin, in bins, within ±0.5.
    pub offset_bins: f32,
    /// The interpolated value at the vertex (same unit as the inputs, e.g. dB).
    pub value: f32,
}

/// The vertex of the parabola through `(−1, left)`, `(0, centre)`,
/// `(1, right)`, where `centre` is a local maximum (values in dB). A flat
/// or degenerate triple returns the centre bin itself.
pub fn quadratic_peak(left: f32, centre: f32, right: f32) -> InterpolatedPeak {
    let curvature = left - 2.0 * centre + right;
    if curvature.is_nan() || curvature >= 0.0 {
        return InterpolatedPeak {
            offset_bins: 0.0,
            value: centre,
        };
    }
    let offset_bins = (0.5 * (left - right) / curvature).clamp(-0.5, 0.5);
    InterpolatedPeak {
        offset_bins,
        value: centre - 0.25 * (left - right) * offset_bins,
    }
}

/// 10·log10 of a linear power, dB; zero (and below) maps to the dB of the
/// smallest positive f32 instead of −∞, so neighbours stay comparable.
pub(crate) fn to_db(power: f32) -> f32 {
    10.0 * power.max(f32::MIN_POSITIVE).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_and_flat_triples_stay_on_the_centre_bin() {
        assert_eq!(quadratic_peak(1.0, 2.0, 1.0).offset_bins, 0.0);
        assert_eq!(quadratic_peak(2.0, 2.0, 2.0).offset_bins, 0.0);
        assert_eq!(quadratic_peak(f32::NAN, 2.0, 1.0).offset_bins, 0.0);
    }

    #[test]
    fn the_offset_leans_toward_the_larger_neighbour() {
        assert!(quadratic_peak(1.0, 2.0, 1.5).offset_bins > 0.0);
        assert!(quadratic_peak(1.5, 2.0, 1.0).offset_bins < 0.0);
        assert!(quadratic_peak(1.999, 2.0, -50.0).offset_bins >= -0.5);
    }
}
