//! The xWR16xx 2-lane, complex 16-bit frame format (conventions §3.2).
//!
//! Each pair of consecutive samples n, n+1 of one receiver travels as four
//! little-endian `i16`: I(n), I(n+1), Q(n), Q(n+1) — lane 0 carries the even
//! samples, lane 1 the odd ones. Within a chirp RX0's samples come first, then
//! RX1's, and chirps follow in transmission order, which is exactly the
//! `[chirp][rx][sample]` order of [`RawCube`]; so a frame is one flat run of
//! sample pairs.

use num_complex::Complex;
use thiserror::Error;

use super::cube::RawCube;
use super::layout::RawFrameLayout;

/// Bytes of one pair of complex samples: I(n), I(n+1), Q(n), Q(n+1).
const BYTES_PER_SAMPLE_PAIR: usize = 8;

/// Why [`decode_frame`] rejected its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DecodeFrameError {
    /// The byte slice is not exactly one frame of the cube's layout.
    #[error("frame is {bytes} bytes, expected {} for {layout}", layout.frame_bytes())]
    WrongLength {
        /// Length of the rejected slice.
        bytes: usize,
        /// Layout of the destination cube.
        layout: RawFrameLayout,
    },
}

/// Why [`encode_frame`] rejected its output buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum EncodeFrameError {
    /// The output buffer is not exactly one frame of the cube's layout.
    #[error("output buffer is {bytes} bytes, expected {} for {layout}", layout.frame_bytes())]
    WrongLength {
        /// Length of the rejected buffer.
        bytes: usize,
        /// Layout of the source cube.
        layout: RawFrameLayout,
    },
}

/// Decodes one frame of `adc_data.bin` (or of the UDP stream) into `cube`.
///
/// `bytes` must be exactly `cube.layout().frame_bytes()` long. Allocates
/// nothing.
pub fn decode_frame(bytes: &[u8], cube: &mut RawCube) -> Result<(), DecodeFrameError> {
    let layout = cube.layout();
    if bytes.len() != layout.frame_bytes() {
        return Err(DecodeFrameError::WrongLength {
            bytes: bytes.len(),
            layout,
        });
    }
    decode_samples(bytes, cube.as_mut_slice());
    Ok(())
}

/// Encodes `cube` as one frame of `adc_data.bin` into `out`, which must be
/// exactly `cube.layout().frame_bytes()` long. Allocates nothing.
pub fn encode_frame(cube: &RawCube, out: &mut [u8]) -> Result<(), EncodeFrameError> {
    let layout = cube.layout();
    if out.len() != layout.frame_bytes() {
        return Err(EncodeFrameError::WrongLength {
            bytes: out.len(),
            layout,
        });
    }
    encode_samples(cube.as_slice(), out);
    Ok(())
}

/// Decodes without checking lengths; callers guarantee `bytes` holds exactly
/// four bytes per sample and an even number of samples (layouts ensure it).
/// Decodes a frame's bytes into a flat `[chirp][rx][sample]` slice of any
/// storage (a [`RawCube`], or a frame in shared memory); `samples` must hold
/// exactly a quarter as many samples as `bytes` has bytes.
pub fn decode_samples_into(
    bytes: &[u8],
    samples: &mut [Complex<i16>],
) -> Result<(), DecodeSamplesError> {
    if bytes.len() != samples.len() * 4 || !samples.len().is_multiple_of(2) {
        return Err(DecodeSamplesError {
            bytes: bytes.len(),
            samples: samples.len(),
        });
    }
    decode_samples(bytes, samples);
    Ok(())
}

/// Why [`decode_samples_into`] refused a buffer pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error(
    "{bytes} bytes cannot fill {samples} complex samples \
     (expected 4 bytes per sample and an even number of samples)"
)]
pub struct DecodeSamplesError {
    /// Length of the byte buffer.
    pub bytes: usize,
    /// Length of the sample buffer.
    pub samples: usize,
}

pub(super) fn decode_samples(bytes: &[u8], samples: &mut [Complex<i16>]) {
    debug_assert_eq!(bytes.len(), samples.len() * 4);
    for (pair, group) in samples
        .chunks_exact_mut(2)
        .zip(bytes.chunks_exact(BYTES_PER_SAMPLE_PAIR))
    {
        let lane = |i: usize| i16::from_le_bytes([group[2 * i], group[2 * i + 1]]);
        pair[0] = Complex::new(lane(0), lane(2));
        pair[1] = Complex::new(lane(1), lane(3));
    }
}

/// Encodes without checking lengths; the counterpart of [`decode_samples`].
pub(super) fn encode_samples(samples: &[Complex<i16>], bytes: &mut [u8]) {
    debug_assert_eq!(bytes.len(), samples.len() * 4);
    for (pair, group) in samples
        .chunks_exact(2)
        .zip(bytes.chunks_exact_mut(BYTES_PER_SAMPLE_PAIR))
    {
        let values = [pair[0].re, pair[1].re, pair[0].im, pair[1].im];
        for (value, out) in values.iter().zip(group.chunks_exact_mut(2)) {
            out.copy_from_slice(&value.to_le_bytes());
        }
    }
}
