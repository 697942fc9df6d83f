//! The stationary (zero-Doppler) slice of the range–Doppler map, two ways.
//!
//! The zero-Doppler bin of a Doppler FFT over the loops is the plain sum
//! over the loops, and the range FFT is linear, so the slice is the range
//! FFT of each virtual channel's loop sum: [`sum_loops`] and then one range
//! FFT per virtual channel (N_tx·N_rx FFTs instead of N_loops·N_tx·N_rx).
//! [`RangeDoppler`] computes the full range–Doppler map (all loops through
//! the range FFT, then a Doppler FFT) for diagnostics and to check the
//! fast path.
//!
//! Host-velocity compensation: a scene point at radial velocity v adds the
//! phase 4π·v·t_c/λ to the chirp starting at t_c = c·T_ch (chirp c of the
//! frame, conventions §2). [`DopplerCompensation`] gives the per-chirp
//! phasors e^(−j4πv·t_c/λ) that remove it, so points at v add coherently in
//! the zero-Doppler bin; this also removes the TDM phase step between the
//! transmitters' chirps that would otherwise bias the angle.

use std::f64::consts::PI;
use std::sync::Arc;

use dimrad_core::dca1000::{RawCubeView, RawFrameLayout};
use num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::range_fft::RangeFft;

/// Per-chirp phasors e^(−j·4π·v·c·T_ch/λ) for chirp c of a frame:
/// multiplying chirp c by its phasor keeps points at radial velocity v
/// (positive = receding) coherent over the frame.
#[derive(Debug, Clone)]
pub struct DopplerCompensation {
    chirp_period_s: f64,
    wavelength_m: f64,
    phasors: Box<[Complex<f32>]>,
}

impl DopplerCompensation {
    /// Storage for `chirps` phasors of chirps `chirp_period_s` apart at
    /// wavelength `wavelength_m` (allocates; start-up).
    pub fn new(chirps: usize, chirp_period_s: f64, wavelength_m: f64) -> Self {
        Self {
            chirp_period_s,
            wavelength_m,
            phasors: vec![Complex::new(1.0, 0.0); chirps].into_boxed_slice(),
        }
    }

    /// The phasors for `radial_velocity_mps`, or `None` (no compensation)
    /// for `None`.
    pub fn phasors(&mut self, radial_velocity_mps: Option<f32>) -> Option<&[Complex<f32>]> {
        let velocity = f64::from(radial_velocity_mps?);
        let step_rad = -4.0 * PI * velocity * self.chirp_period_s / self.wavelength_m;
        for (chirp, phasor) in self.phasors.iter_mut().enumerate() {
            let (sin, cos) = (step_rad * chirp as f64).sin_cos();
            *phasor = Complex::new(cos as f32, sin as f32);
        }
        Some(&self.phasors)
    }
}

/// I and Q values per chunk of [`sum_loops`]'s integer path (1 KiB of
/// partial sums on the stack).
const LOOP_SUM_CHUNK: usize = 256;

/// Sums the frame's first `loops` loops sample by sample into `sum`, laid
/// out like one loop of the cube, `[tx slot][rx][sample]`; with
/// `compensation` (one phasor per chirp, [`DopplerCompensation`]) each chirp
/// is rotated first.
///
/// # Panics
/// If `sum` is not one loop long, `compensation` not one phasor per chirp
/// or `loops` more than the frame has.
pub fn sum_loops(
    cube: RawCubeView<'_>,
    loops: usize,
    compensation: Option<&[Complex<f32>]>,
    sum: &mut [Complex<f32>],
) {
    let layout = cube.layout();
    let chirp_len = layout.rx_channels() * layout.samples_per_chirp();
    let loop_len = layout.tx_channels() * chirp_len;
    assert_eq!(sum.len(), loop_len, "loop sum buffer of the wrong size");
    assert!(
        loops <= layout.loops(),
        "{loops} loops of {}",
        layout.loops()
    );
    let summed = &cube.as_slice()[..loops * loop_len];
    match compensation {
        None => {
            let values: &[i16] = bytemuck::cast_slice(summed);
            let sums: &mut [f32] = bytemuck::cast_slice_mut(sum);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, as checked just above.
                unsafe { sum_values_avx2(values, sums) };
                return;
            }
            sum_values(values, sums);
        }
        Some(phasors) => {
            sum.fill(Complex::new(0.0, 0.0));
            assert_eq!(phasors.len(), layout.chirps_per_frame());
            let chirps = summed.chunks_exact(chirp_len);
            for (chirp, (samples, &phasor)) in chirps.zip(phasors).enumerate() {
                let slot = chirp % layout.tx_channels();
                let acc = &mut sum[slot * chirp_len..(slot + 1) * chirp_len];
                for (acc, x) in acc.iter_mut().zip(samples) {
                    *acc += Complex::new(f32::from(x.re), f32::from(x.im)) * phasor;
                }
            }
        }
    }
}

/// `sums[i]` = Σ over the loops of the I or Q value i of a loop: integer
/// sums over the flat values, a chunk at a time so that the partial sums
/// stay in L1 (or registers) while every loop's chunk is added.
#[inline(always)]
fn sum_values(values: &[i16], sums: &mut [f32]) {
    let loop_values = sums.len();
    for (chunk_index, sums) in sums.chunks_mut(LOOP_SUM_CHUNK).enumerate() {
        let start = chunk_index * LOOP_SUM_CHUNK;
        let mut partial = [0i32; LOOP_SUM_CHUNK];
        let partial = &mut partial[..sums.len()];
        for loop_start in (start..values.len()).step_by(loop_values) {
            let block = &values[loop_start..loop_start + partial.len()];
            for (lane, &value) in partial.iter_mut().zip(block) {
                *lane += i32::from(value);
            }
        }
        for (sum, &lane) in sums.iter_mut().zip(&*partial) {
            *sum = lane as f32;
        }
    }
}

/// [`sum_values`] compiled for AVX2 (16 values per instruction instead of
/// the baseline's 8): the largest single cost of the fast path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sum_values_avx2(values: &[i16], sums: &mut [f32]) {
    sum_values(values, sums);
}

/// The full range–Doppler map of a frame: a range FFT of every chirp of
/// every virtual channel, then a Doppler FFT over the loops (N_loops points,
/// so that bin 0 is exactly the loop sum). Buffers are allocated at creation.
pub struct RangeDoppler {
    layout: RawFrameLayout,
    range_bins: usize,
    doppler_fft: Arc<dyn Fft<f32>>,
    /// Range spectra, `[loop][array position][range bin]`.
    range_spectra: Box<[Complex<f32>]>,
    /// Range–Doppler map, `[array position][range bin][Doppler bin]`.
    map: Box<[Complex<f32>]>,
    scratch: Box<[Complex<f32>]>,
}

impl std::fmt::Debug for RangeDoppler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeDoppler")
            .field("layout", &self.layout)
            .field("range_bins", &self.range_bins)
            .finish_non_exhaustive()
    }
}

impl RangeDoppler {
    /// Buffers and a Doppler plan for frames of `layout` with `range_bins`
    /// range bins (allocates; start-up).
    pub fn new(planner: &mut FftPlanner<f32>, layout: RawFrameLayout, range_bins: usize) -> Self {
        let doppler_fft = planner.plan_fft_forward(layout.loops());
        let len = layout.loops() * layout.virtual_channels() * range_bins;
        Self {
            layout,
            range_bins,
            scratch: vec![Complex::new(0.0, 0.0); doppler_fft.get_inplace_scratch_len()]
                .into_boxed_slice(),
            doppler_fft,
            range_spectra: vec![Complex::new(0.0, 0.0); len].into_boxed_slice(),
            map: vec![Complex::new(0.0, 0.0); len].into_boxed_slice(),
        }
    }

    /// Computes the map of `cube`. `position[slot · N_rx + rx]` is the array
    /// position (virtual channel) of that receiver in that TX slot;
    /// `compensation` as for [`sum_loops`].
    pub fn compute(
        &mut self,
        cube: RawCubeView<'_>,
        compensation: Option<&[Complex<f32>]>,
        range_fft: &mut RangeFft,
        position: &[usize],
    ) {
        let layout = self.layout;
        let (rx_channels, tx_channels) = (layout.rx_channels(), layout.tx_channels());
        let bins = self.range_bins;
        for chirp in 0..layout.chirps_per_frame() {
            let (loop_index, slot) = (chirp / tx_channels, chirp % tx_channels);
            let phasor = compensation.map_or(Complex::new(1.0, 0.0), |phasors| phasors[chirp]);
            for rx in 0..rx_channels {
                let channel = position[slot * rx_channels + rx];
                let start = (loop_index * layout.virtual_channels() + channel) * bins;
                let samples = cube
                    .chirp(chirp, rx)
                    .iter()
                    .map(|x| Complex::new(f32::from(x.re), f32::from(x.im)) * phasor);
                range_fft.load(
                    channel,
                    samples,
                    &mut self.range_spectra[start..start + bins],
                );
            }
        }
        range_fft.transform(&mut self.range_spectra);
        let loops = layout.loops();
        let per_loop = layout.virtual_channels() * bins;
        for (cell, doppler) in self.map.chunks_exact_mut(loops).enumerate() {
            for (loop_index, value) in doppler.iter_mut().enumerate() {
                *value = self.range_spectra[loop_index * per_loop + cell];
            }
        }
        self.doppler_fft
            .process_with_scratch(&mut self.map, &mut self.scratch);
    }

    /// Doppler bins per range bin (the loops per frame).
    pub fn doppler_bins(&self) -> usize {
        self.layout.loops()
    }

    /// The last map, `[array position][range bin][Doppler bin]`, Doppler bin
    /// 0 = zero velocity, bin d ↔ d/N_loops cycles per loop (FFT order).
    pub fn map(&self) -> &[Complex<f32>] {
        &self.map
    }

    /// Writes the sum of the last map's range spectra over its first `loops`
    /// loops into `slice`, `[array position][range bin]` (what the fast path
    /// gets from [`sum_loops`] over those loops and a range FFT).
    pub fn leading_loops_into(&self, loops: usize, slice: &mut [Complex<f32>]) {
        let per_loop = slice.len();
        debug_assert_eq!(per_loop, self.layout.virtual_channels() * self.range_bins);
        slice.fill(Complex::new(0.0, 0.0));
        for spectra in self.range_spectra.chunks_exact(per_loop).take(loops) {
            for (sum, value) in slice.iter_mut().zip(spectra) {
                *sum += value;
            }
        }
    }

    /// Writes the zero-Doppler bin of the last map into `slice`,
    /// `[array position][range bin]`.
    pub fn zero_doppler_into(&self, slice: &mut [Complex<f32>]) {
        for (value, doppler) in slice
            .iter_mut()
            .zip(self.map.chunks_exact(self.doppler_bins()))
        {
            *value = doppler[0];
        }
    }
}

#[cfg(test)]
mod tests {
    use dimrad_core::dca1000::RawCube;

    use super::*;

    #[test]
    fn compensation_phasors_undo_the_doppler_phase_of_their_chirp() {
        let (v, t_c, lambda) = (2.0f32, 64e-6, 3.9e-3);
        let mut compensation = DopplerCompensation::new(16, t_c, lambda);
        assert_eq!(compensation.phasors(None), None);
        let phasors = compensation.phasors(Some(v)).unwrap();
        for (chirp, phasor) in phasors.iter().enumerate() {
            let doppler = 4.0 * PI * f64::from(v) * chirp as f64 * t_c / lambda;
            let rotated = *phasor * Complex::from_polar(1.0, doppler as f32);
            assert!((rotated - Complex::new(1.0, 0.0)).norm() < 1e-4);
        }
    }

    #[test]
    fn the_loop_sum_adds_each_slot_over_the_loops() {
        let layout = RawFrameLayout::new(2, 1, 2, 3).unwrap();
        let mut cube = RawCube::new(layout);
        for (i, x) in cube.as_mut_slice().iter_mut().enumerate() {
            *x = Complex::new(i as i16, 1);
        }
        let mut sum = [Complex::new(0.0, 0.0); 4];
        sum_loops(cube.view(), 3, None, &mut sum);
        // Sample j of the loop at index j, j + 4, j + 8.
        for (j, value) in sum.iter().enumerate() {
            assert_eq!(*value, Complex::new((3 * j + 12) as f32, 3.0));
        }
        let unit = [Complex::new(1.0, 0.0); 6];
        let mut compensated = [Complex::new(0.0, 0.0); 4];
        sum_loops(cube.view(), 3, Some(&unit), &mut compensated);
        assert_eq!(compensated, sum);
        // The first two loops: sample j at index j and j + 4.
        sum_loops(cube.view(), 2, None, &mut sum);
        for (j, value) in sum.iter().enumerate() {
            assert_eq!(*value, Complex::new((2 * j + 4) as f32, 2.0));
        }
    }
}
