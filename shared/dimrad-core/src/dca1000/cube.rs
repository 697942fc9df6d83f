//! One frame of raw ADC samples: in preallocated storage ([`RawCube`]), or
//! borrowed from storage someone else owns ([`RawCubeView`], e.g. a frame in
//! shared memory, read in place).

use std::ops::Range;

use num_complex::Complex;
use thiserror::Error;

use super::layout::RawFrameLayout;

/// One frame of complex 16-bit ADC samples, laid out `[chirp][rx][sample]`
/// with chirps in transmission order (chirp c = loop · tx_channels + tx).
///
/// All storage is allocated by [`RawCube::new`]; decoding a frame into it, or
/// reading and writing samples, allocates nothing. Index arguments out of
/// range panic, like slice indexing, instead of silently reading a
/// neighbouring chirp. [`RawCube::view`] lends it to whatever reads frames
/// (the DSP chain) as a [`RawCubeView`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCube {
    layout: RawFrameLayout,
    samples: Box<[Complex<i16>]>,
}

/// One frame of complex 16-bit ADC samples in borrowed storage, laid out
/// like a [`RawCube`]: what the DSP chain reads, so that a frame in shared
/// memory is processed where it lies instead of being copied into a cube
/// first.
///
/// Built by [`RawCubeView::new`], which checks the samples against the
/// layout, or by [`RawCube::view`]. Index arguments out of range panic, as
/// for [`RawCube`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawCubeView<'a> {
    layout: RawFrameLayout,
    samples: &'a [Complex<i16>],
}

/// Why [`RawCubeView::new`] rejected a run of samples: its length is not
/// the layout's frame (a frame of another profile would be misread).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("{samples} complex samples, a frame of {layout} holds {expected}")]
pub struct CubeLengthError {
    /// The layout the samples were checked against.
    pub layout: RawFrameLayout,
    /// The complex samples given.
    pub samples: usize,
    /// The complex samples of one frame of `layout`.
    pub expected: usize,
}

impl<'a> RawCubeView<'a> {
    /// Views `samples` (`[chirp][rx][sample]` flattened) as one frame of
    /// `layout`, without copying; an error unless they are exactly one
    /// frame long.
    pub fn new(
        layout: RawFrameLayout,
        samples: &'a [Complex<i16>],
    ) -> Result<Self, CubeLengthError> {
        let expected = layout.complex_samples_per_frame();
        if samples.len() != expected {
            return Err(CubeLengthError {
                layout,
                samples: samples.len(),
                expected,
            });
        }
        Ok(Self { layout, samples })
    }

    /// The layout of the frame.
    pub fn layout(self) -> RawFrameLayout {
        self.layout
    }

    /// The `samples_per_chirp` samples of receiver `rx` in chirp `chirp`
    /// (transmission order).
    ///
    /// # Panics
    /// If `chirp` or `rx` is out of range.
    pub fn chirp(self, chirp: usize, rx: usize) -> &'a [Complex<i16>] {
        &self.samples[chirp_range(self.layout, chirp, rx)]
    }

    /// Sample `n` of receiver `rx` in chirp `chirp`.
    ///
    /// # Panics
    /// If any index is out of range.
    pub fn sample(self, chirp: usize, rx: usize, n: usize) -> Complex<i16> {
        self.chirp(chirp, rx)[n]
    }

    /// The samples of virtual antenna `k` = `rx_channels` · tx + rx in loop
    /// `loop_index` (conventions: k = 4 · tx + rx for 4 receivers).
    ///
    /// # Panics
    /// If `loop_index` or `k` is out of range.
    pub fn virtual_channel(self, loop_index: usize, k: usize) -> &'a [Complex<i16>] {
        let (chirp, rx) = self.layout.chirp_of_virtual_channel(loop_index, k);
        self.chirp(chirp, rx)
    }

    /// All samples, `[chirp][rx][sample]` flattened.
    pub fn as_slice(self) -> &'a [Complex<i16>] {
        self.samples
    }
}

impl RawCube {
    /// Allocates a zeroed frame for `layout`.
    pub fn new(layout: RawFrameLayout) -> Self {
        Self {
            layout,
            samples: vec![Complex::new(0, 0); layout.complex_samples_per_frame()]
                .into_boxed_slice(),
        }
    }

    /// The layout this frame was allocated for.
    pub fn layout(&self) -> RawFrameLayout {
        self.layout
    }

    /// The frame as a borrowed view, for the readers of frames (the DSP
    /// chain), which take views so that they also read frames in place.
    pub fn view(&self) -> RawCubeView<'_> {
        RawCubeView {
            layout: self.layout,
            samples: &self.samples,
        }
    }

    /// The `samples_per_chirp` samples of receiver `rx` in chirp `chirp`
    /// (transmission order).
    ///
    /// # Panics
    /// If `chirp` or `rx` is out of range.
    pub fn chirp(&self, chirp: usize, rx: usize) -> &[Complex<i16>] {
        self.view().chirp(chirp, rx)
    }

    /// Mutable version of [`RawCube::chirp`].
    pub fn chirp_mut(&mut self, chirp: usize, rx: usize) -> &mut [Complex<i16>] {
        let range = chirp_range(self.layout, chirp, rx);
        &mut self.samples[range]
    }

    /// Sample `n` of receiver `rx` in chirp `chirp`.
    ///
    /// # Panics
    /// If any index is out of range.
    pub fn sample(&self, chirp: usize, rx: usize, n: usize) -> Complex<i16> {
        self.view().sample(chirp, rx, n)
    }

    /// Mutable version of [`RawCube::sample`].
    pub fn sample_mut(&mut self, chirp: usize, rx: usize, n: usize) -> &mut Complex<i16> {
        &mut self.chirp_mut(chirp, rx)[n]
    }

    /// The samples of virtual antenna `k` = `rx_channels` · tx + rx in loop
    /// `loop_index` (conventions: k = 4 · tx + rx for 4 receivers).
    ///
    /// # Panics
    /// If `loop_index` or `k` is out of range.
    pub fn virtual_channel(&self, loop_index: usize, k: usize) -> &[Complex<i16>] {
        self.view().virtual_channel(loop_index, k)
    }

    /// Mutable version of [`RawCube::virtual_channel`].
    pub fn virtual_channel_mut(&mut self, loop_index: usize, k: usize) -> &mut [Complex<i16>] {
        let (chirp, rx) = self.layout.chirp_of_virtual_channel(loop_index, k);
        self.chirp_mut(chirp, rx)
    }

    /// All samples, `[chirp][rx][sample]` flattened.
    pub fn as_slice(&self) -> &[Complex<i16>] {
        &self.samples
    }

    /// All samples, mutable, `[chirp][rx][sample]` flattened.
    pub fn as_mut_slice(&mut self) -> &mut [Complex<i16>] {
        &mut self.samples
    }
}

/// The index range of receiver `rx` in chirp `chirp` in a frame of `layout`.
///
/// # Panics
/// If `chirp` or `rx` is out of range.
fn chirp_range(layout: RawFrameLayout, chirp: usize, rx: usize) -> Range<usize> {
    assert!(
        chirp < layout.chirps_per_frame(),
        "chirp {chirp} out of range for {} chirps",
        layout.chirps_per_frame()
    );
    assert!(
        rx < layout.rx_channels(),
        "rx {rx} out of range for {} receivers",
        layout.rx_channels()
    );
    let start = (chirp * layout.rx_channels() + rx) * layout.samples_per_chirp();
    start..start + layout.samples_per_chirp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accessors_agree_on_one_storage() {
        let layout = RawFrameLayout::new(4, 2, 2, 2).unwrap();
        let mut cube = RawCube::new(layout);
        *cube.sample_mut(3, 1, 2) = Complex::new(7, -7);
        assert_eq!(cube.chirp(3, 1)[2], Complex::new(7, -7));
        // Chirp 3 is loop 1, tx 1; k = 2 · 1 + 1 = 3.
        assert_eq!(cube.virtual_channel(1, 3)[2], Complex::new(7, -7));
        assert_eq!(cube.as_slice()[(3 * 2 + 1) * 4 + 2], Complex::new(7, -7));
        cube.virtual_channel_mut(0, 2)[0] = Complex::new(1, 1);
        assert_eq!(cube.sample(1, 0, 0), Complex::new(1, 1));
    }

    #[test]
    fn a_view_reads_borrowed_samples_in_place_as_a_cube_reads_its_own() {
        let layout = RawFrameLayout::new(4, 2, 2, 2).unwrap();
        let mut cube = RawCube::new(layout);
        for (i, x) in cube.as_mut_slice().iter_mut().enumerate() {
            *x = Complex::new(i as i16, -(i as i16));
        }
        let foreign = cube.as_slice().to_vec();
        let view = RawCubeView::new(layout, &foreign).unwrap();
        assert_eq!(view, cube.view());
        assert_eq!(view.as_slice().as_ptr(), foreign.as_ptr());
        assert_eq!(view.layout(), layout);
        assert_eq!(view.chirp(3, 1), cube.chirp(3, 1));
        assert_eq!(view.virtual_channel(1, 3), cube.virtual_channel(1, 3));
        assert_eq!(view.sample(2, 0, 3), cube.sample(2, 0, 3));
    }

    #[test]
    fn a_view_of_the_wrong_length_is_rejected_with_both_lengths() {
        let layout = RawFrameLayout::new(4, 2, 2, 2).unwrap();
        let samples = [Complex::new(0, 0); 31];
        let error = RawCubeView::new(layout, &samples).unwrap_err();
        assert_eq!(
            error,
            CubeLengthError {
                layout,
                samples: 31,
                expected: 32
            }
        );
        assert_eq!(
            error.to_string(),
            "31 complex samples, a frame of 4 samples × 2 RX × 4 chirps holds 32"
        );
    }

    #[test]
    #[should_panic(expected = "rx 2 out of range")]
    fn an_rx_out_of_range_panics_instead_of_reading_the_next_chirp() {
        let cube = RawCube::new(RawFrameLayout::new(4, 2, 1, 1).unwrap());
        let _ = cube.chirp(0, 2);
    }
}
