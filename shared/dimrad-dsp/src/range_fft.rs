//! The range FFT: each virtual channel's samples weighted by the window and
//! the channel's RX-phase compensation, zero padded, transformed by one
//! reused rustfft plan with caller-independent scratch.
//!
//! A target at range R beats at f_b = 2SR/c and lands in bin f_b·N_fft/f_s
//! of the forward FFT (conventions §2).
//!
//! ```
//! use dimrad_dsp::range_fft::RangeFft;
//! use num_complex::Complex;
//! use rustfft::FftPlanner;
//!
//! let mut planner = FftPlanner::new();
//! let mut fft = RangeFft::new(&mut planner, 16, &[1.0; 8], &[Complex::new(1.0, 0.0)]);
//! // A tone at 2 cycles per 8 samples: bin 4 of the 16-point FFT.
//! let tone = (0..8).map(|n| Complex::from_polar(1.0f32, std::f32::consts::PI * n as f32 / 2.0));
//! let mut spectrum = vec![Complex::new(0.0, 0.0); 16];
//! fft.load(0, tone, &mut spectrum);
//! fft.transform(&mut spectrum);
//! let peak = (0..16).max_by(|&a, &b| spectrum[a].norm().total_cmp(&spectrum[b].norm()));
//! assert_eq!(peak, Some(4));
//! ```

use std::sync::Arc;

use num_complex::Complex;
use rustfft::{Fft, FftPlanner};

/// A range FFT of one size for a fixed set of channels.
pub struct RangeFft {
    fft: Arc<dyn Fft<f32>>,
    size: usize,
    samples: usize,
    /// Window × channel gain, `[channel][sample]`.
    weights: Box<[Complex<f32>]>,
    scratch: Box<[Complex<f32>]>,
}

impl std::fmt::Debug for RangeFft {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeFft")
            .field("size", &self.size)
            .field("samples", &self.samples)
            .field("channels", &(self.weights.len() / self.samples))
            .finish_non_exhaustive()
    }
}

impl RangeFft {
    /// Plans an FFT of `size` points for chirps of `window.len()` samples and
    /// one channel per entry of `channel_gains` (allocates; start-up).
    ///
    /// # Panics
    /// If `size` is smaller than the window.
    pub fn new(
        planner: &mut FftPlanner<f32>,
        size: usize,
        window: &[f32],
        channel_gains: &[Complex<f32>],
    ) -> Self {
        assert!(
            size >= window.len(),
            "range FFT of {size} points for {} samples",
            window.len()
        );
        let fft = planner.plan_fft_forward(size);
        let weights = channel_gains
            .iter()
            .flat_map(|&gain| window.iter().map(move |&w| gain * w))
            .collect();
        Self {
            scratch: vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()].into_boxed_slice(),
            fft,
            size,
            samples: window.len(),
            weights,
        }
    }

    /// Points of the FFT (range bins).
    pub fn size(&self) -> usize {
        self.size
    }

    /// Writes the samples of `channel`, weighted, into `out[..samples]` and
    /// zeros into the rest of `out` (one FFT's worth: `size` points).
    /// `samples` must yield exactly the samples per chirp.
    pub fn load(
        &self,
        channel: usize,
        samples: impl IntoIterator<Item = Complex<f32>>,
        out: &mut [Complex<f32>],
    ) {
        debug_assert_eq!(out.len(), self.size);
        let weights = &self.weights[channel * self.samples..(channel + 1) * self.samples];
        let (head, padding) = out.split_at_mut(self.samples);
        for ((slot, weight), sample) in head.iter_mut().zip(weights).zip(samples) {
            *slot = sample * weight;
        }
        padding.fill(Complex::new(0.0, 0.0));
    }

    /// Transforms `spectra` in place: one FFT per `size` consecutive points.
    ///
    /// # Panics
    /// If the length is not a multiple of the FFT size.
    pub fn transform(&mut self, spectra: &mut [Complex<f32>]) {
        assert!(spectra.len().is_multiple_of(self.size));
        self.fft.process_with_scratch(spectra, &mut self.scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::window::WindowKind;

    /// X[m] = Σ x[n] e^{−j2πmn/N}, the O(N²) definition, in f64.
    fn naive_dft(input: &[Complex<f64>]) -> Vec<Complex<f64>> {
        let n = input.len();
        (0..n)
            .map(|m| {
                input
                    .iter()
                    .enumerate()
                    .map(|(k, &x)| {
                        let phase = -2.0 * std::f64::consts::PI * (m * k % n) as f64 / n as f64;
                        x * Complex::from_polar(1.0, phase)
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn the_rustfft_path_equals_a_plain_dft_of_the_weighted_zero_padded_chirp() {
        let samples = 144;
        let window = WindowKind::Hann.coefficients(samples);
        let gains = [Complex::new(1.0, 0.0), Complex::from_polar(0.9f32, 0.7)];
        let mut fft = RangeFft::new(&mut FftPlanner::new(), 256, &window, &gains);
        // A deterministic, broadband chirp: two tones and a ramp.
        let chirp: Vec<Complex<f32>> = (0..samples)
            .map(|n| {
                let n = n as f32;
                Complex::from_polar(800.0, 0.37 * n)
                    + Complex::from_polar(200.0, -1.3 * n)
                    + Complex::new(n, -2.0 * n)
            })
            .collect();
        let mut spectrum = vec![Complex::new(0.0, 0.0); 256];
        fft.load(1, chirp.iter().copied(), &mut spectrum);
        fft.transform(&mut spectrum);

        let mut reference_input = vec![Complex::new(0.0, 0.0); 256];
        for (n, x) in chirp.iter().enumerate() {
            let weighted = x * gains[1] * window[n];
            reference_input[n] = Complex::new(f64::from(weighted.re), f64::from(weighted.im));
        }
        let reference = naive_dft(&reference_input);
        let peak = reference.iter().map(|x| x.norm()).fold(0.0, f64::max);
        for (got, want) in spectrum.iter().zip(&reference) {
            let got = Complex::new(f64::from(got.re), f64::from(got.im));
            assert!((got - want).norm() < 1e-5 * peak, "{got} vs {want}");
        }
    }
}
