//! The angle FFT over the virtual array and the peak search on its profile.
//!
//! Channel k of the λ/2 array sees a far-field target at elevation θ with
//! phase +π·k·sin θ (conventions §2), so the forward FFT of the N_A channels,
//! zero padded to N points, peaks at bin m = N·sin θ / 2 (m taken in
//! −N/2..N/2): θ = asin(2m/N), positive up. No window: the unweighted array
//! has the narrowest beam (about 1.78/N_A rad) and −13 dB sidelobes.
//!
//! ```
//! use dimrad_dsp::angle::AngleFft;
//! use num_complex::Complex;
//! use rustfft::FftPlanner;
//!
//! let mut fft = AngleFft::new(&mut FftPlanner::new(), 64, 8);
//! let theta = 20f32.to_radians();
//! let mut spectrum = [Complex::new(0.0, 0.0); 64];
//! fft.transform_into(&mut spectrum, |_, k| {
//!     Complex::from_polar(1.0, std::f32::consts::PI * k as f32 * theta.sin())
//! });
//! let peak = (0..64).max_by(|&a, &b| spectrum[a].norm().total_cmp(&spectrum[b].norm())).unwrap();
//! assert!((fft.angle_rad(peak as f32) - theta).abs() < 1f32.to_radians());
//! ```

use std::sync::Arc;

use num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::interp::{quadratic_peak, to_db};

/// A zero-padded angle FFT of one size over a fixed number of channels.
pub struct AngleFft {
    fft: Arc<dyn Fft<f32>>,
    size: usize,
    channels: usize,
    scratch: Box<[Complex<f32>]>,
}

impl std::fmt::Debug for AngleFft {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AngleFft")
            .field("size", &self.size)
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

impl AngleFft {
    /// Plans an angle FFT of `size` points over `channels` channels
    /// (allocates; start-up).
    ///
    /// # Panics
    /// If `size` is smaller than `channels`.
    pub fn new(planner: &mut FftPlanner<f32>, size: usize, channels: usize) -> Self {
        assert!(
            size >= channels,
            "angle FFT of {size} points for {channels} channels"
        );
        let fft = planner.plan_fft_forward(size);
        Self {
            scratch: vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()].into_boxed_slice(),
            fft,
            size,
            channels,
        }
    }

    /// Points of the FFT (angle bins).
    pub fn size(&self) -> usize {
        self.size
    }

    /// Fills `spectra` (a whole number of `size`-point spectra) with the
    /// angle spectra of `channel_value(spectrum, channel)`, zero padded.
    ///
    /// # Panics
    /// If the length is not a multiple of the FFT size.
    pub fn transform_into(
        &mut self,
        spectra: &mut [Complex<f32>],
        mut channel_value: impl FnMut(usize, usize) -> Complex<f32>,
    ) {
        assert!(spectra.len().is_multiple_of(self.size));
        for (index, spectrum) in spectra.chunks_exact_mut(self.size).enumerate() {
            let (head, padding) = spectrum.split_at_mut(self.channels);
            for (channel, value) in head.iter_mut().enumerate() {
                *value = channel_value(index, channel);
            }
            padding.fill(Complex::new(0.0, 0.0));
        }
        self.fft.process_with_scratch(spectra, &mut self.scratch);
    }

    /// The angle θ, rad, of a (fractional) bin in FFT order: bins from N/2
    /// on are negative angles; sin θ = 2m/N clamped to ±1.
    pub fn angle_rad(&self, bin: f32) -> f32 {
        let n = self.size as f32;
        let signed = if bin >= n / 2.0 { bin - n } else { bin };
        (2.0 * signed / n).clamp(-1.0, 1.0).asin()
    }

    /// The FFT-order bin of column `column` of an angle-sorted map
    /// (column 0 = −90°, column N/2 = boresight).
    pub fn bin_of_column(&self, column: usize) -> usize {
        (column + self.size / 2) % self.size
    }
}

/// A local maximum of an angle power profile, interpolated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnglePeak {
    /// Fractional bin in FFT order (may be slightly negative for a peak
    /// just right of bin 0's wrap-around).
    pub bin: f32,
    /// Interpolated peak power, dB.
    pub power_db: f32,
}

/// Calls `emit` for every local maximum of the circular profile `power`
/// (linear power per bin, FFT order) above `floor` and above
/// `dynamic_range_ratio` times the profile's highest bin; the peak is
/// interpolated on the log magnitude (dB computed only at the peaks).
pub fn find_peaks(
    power: &[f32],
    floor: f32,
    dynamic_range_ratio: f32,
    mut emit: impl FnMut(AnglePeak),
) {
    let n = power.len();
    let highest = power.iter().copied().fold(0.0, f32::max);
    let floor = floor.max(highest * dynamic_range_ratio);
    for m in 0..n {
        let (left, centre, right) = (power[(m + n - 1) % n], power[m], power[(m + 1) % n]);
        if centre > left && centre >= right && centre > floor {
            let peak = quadratic_peak(to_db(left), to_db(centre), to_db(right));
            emit(AnglePeak {
                bin: m as f32 + peak.offset_bins,
                power_db: peak.value,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_map_to_angles_with_negative_angles_in_the_upper_half() {
        let fft = AngleFft::new(&mut FftPlanner::new(), 64, 8);
        assert_eq!(fft.angle_rad(0.0), 0.0);
        assert!((fft.angle_rad(16.0) - 30f32.to_radians()).abs() < 1e-6);
        assert!((fft.angle_rad(48.0) + 30f32.to_radians()).abs() < 1e-6);
        assert!((fft.angle_rad(32.0) + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((fft.angle_rad(-0.5) - fft.angle_rad(63.5)).abs() < 1e-6);
        assert!(fft.angle_rad(60.0) < 0.0);
        assert_eq!(fft.bin_of_column(32), 0);
        assert_eq!(fft.bin_of_column(0), 32);
    }

    #[test]
    fn peak_search_keeps_peaks_above_the_floor_and_near_the_top() {
        let mut profile = [1.0f32; 16];
        profile[3] = 1000.0;
        profile[9] = 300.0;
        profile[12] = 20.0; // above the floor, more than 10 dB below the top
        profile[6] = 5.0; // below the floor
        profile[15] = 1200.0;
        let mut found = Vec::new();
        find_peaks(&profile, 10.0, 0.1, |peak| {
            found.push(peak.bin.round() as usize)
        });
        assert_eq!(found, [3, 9, 15]);
    }
}
