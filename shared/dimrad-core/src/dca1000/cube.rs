//! One frame of raw ADC samples in preallocated storage.

use num_complex::Complex;

use super::layout::RawFrameLayout;

/// One frame of complex 16-bit ADC samples, laid out `[chirp][rx][sample]`
/// with chirps in transmission order (chirp c = loop · tx_channels + tx).
///
/// All storage is allocated by [`RawCube::new`]; decoding a frame into it, or
/// reading and writing samples, allocates nothing. Index arguments out of
/// range panic, like slice indexing, instead of silently reading a
/// neighbouring chirp.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCube {
    layout: RawFrameLayout,
    samples: Box<[Complex<i16>]>,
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

    /// The `samples_per_chirp` samples of receiver `rx` in chirp `chirp`
    /// (transmission order).
    ///
    /// # Panics
    /// If `chirp` or `rx` is out of range.
    pub fn chirp(&self, chirp: usize, rx: usize) -> &[Complex<i16>] {
        let range = self.chirp_range(chirp, rx);
        &self.samples[range]
    }

    /// Mutable version of [`RawCube::chirp`].
    pub fn chirp_mut(&mut self, chirp: usize, rx: usize) -> &mut [Complex<i16>] {
        let range = self.chirp_range(chirp, rx);
        &mut self.samples[range]
    }

    /// Sample `n` of receiver `rx` in chirp `chirp`.
    ///
    /// # Panics
    /// If any index is out of range.
    pub fn sample(&self, chirp: usize, rx: usize, n: usize) -> Complex<i16> {
        self.chirp(chirp, rx)[n]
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
        let (chirp, rx) = self.layout.chirp_of_virtual_channel(loop_index, k);
        self.chirp(chirp, rx)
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

    fn chirp_range(&self, chirp: usize, rx: usize) -> std::ops::Range<usize> {
        let layout = self.layout;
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
    #[should_panic(expected = "rx 2 out of range")]
    fn an_rx_out_of_range_panics_instead_of_reading_the_next_chirp() {
        let cube = RawCube::new(RawFrameLayout::new(4, 2, 1, 1).unwrap());
        let _ = cube.chirp(0, 2);
    }
}
