//! Window functions for the range FFT, computed once at start-up.
//!
//! ```
//! use dimrad_dsp::window::WindowKind;
//!
//! let hann = WindowKind::Hann.coefficients(5);
//! assert_eq!(hann.len(), 5);
//! assert!(hann[0].abs() < 1e-7 && (hann[2] - 1.0).abs() < 1e-7);
//! ```

use std::f64::consts::PI;

use serde::Deserialize;

/// The shape of a window; symmetric (the first and last coefficients equal).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindowKind {
    /// No weighting: the narrowest main lobe, −13 dB sidelobes.
    Rectangular,
    /// Raised cosine: −31 dB sidelobes, main lobe twice the rectangular one.
    #[default]
    Hann,
    /// Classic Blackman (0.42, 0.5, 0.08): −58 dB sidelobes, main lobe three
    /// times the rectangular one.
    Blackman,
}

impl WindowKind {
    /// The `len` coefficients of this window (allocates; for start-up).
    pub fn coefficients(self, len: usize) -> Vec<f32> {
        let denominator = len.saturating_sub(1).max(1) as f64;
        (0..len)
            .map(|n| {
                let x = 2.0 * PI * n as f64 / denominator;
                let w = match self {
                    Self::Rectangular => 1.0,
                    Self::Hann => 0.5 - 0.5 * x.cos(),
                    Self::Blackman => 0.42 - 0.5 * x.cos() + 0.08 * (2.0 * x).cos(),
                };
                w as f32
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_symmetric_and_peak_in_the_middle() {
        for kind in [
            WindowKind::Rectangular,
            WindowKind::Hann,
            WindowKind::Blackman,
        ] {
            let w = kind.coefficients(9);
            for n in 0..9 {
                assert!((w[n] - w[8 - n]).abs() < 1e-6, "{kind:?} not symmetric");
                assert!(w[n] <= w[4] + 1e-6);
            }
            assert!((w[4] - 1.0).abs() < 1e-6);
        }
        assert!(WindowKind::Blackman.coefficients(9)[0].abs() < 1e-6);
    }
}
