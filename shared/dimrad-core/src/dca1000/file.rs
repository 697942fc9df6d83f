//! Streaming `adc_data.bin` one frame at a time over caller-provided
//! [`Read`] and [`Write`] (conventions §3.2).

use std::io::{self, ErrorKind, Read, Write};

use thiserror::Error;

use super::codec::{decode_samples, encode_samples};
use super::cube::RawCube;
use super::layout::RawFrameLayout;

/// Where and when a frame read by [`AdcFileReader`] belongs in the recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameInfo {
    /// Frame number in the file, from 0.
    pub index: u64,
    /// Acquisition time, seconds from the start of the recording:
    /// index · frame period.
    pub t_s: f64,
}

/// Why [`AdcFileReader::next_frame`] failed.
#[derive(Debug, Error)]
pub enum AdcReadError {
    /// The underlying reader failed (other than `Interrupted`, which is
    /// retried). The bytes read so far are kept: calling again resumes the
    /// frame, so a `WouldBlock` or `TimedOut` source loses nothing.
    #[error("reading the raw ADC capture failed: {0}")]
    Io(#[from] io::Error),
    /// The destination cube was allocated for another layout than the reader.
    #[error("cube holds {cube}, expected {reader} as the reader was created for")]
    LayoutMismatch {
        /// Layout the reader was created with.
        reader: RawFrameLayout,
        /// Layout of the cube passed in.
        cube: RawFrameLayout,
    },
}

/// Why [`AdcFileWriter::write_frame`] failed.
#[derive(Debug, Error)]
pub enum AdcWriteError {
    /// The underlying writer failed; part of the frame may have been written.
    #[error("writing the raw ADC capture failed: {0}")]
    Io(#[from] io::Error),
    /// The cube was allocated for another layout than the writer.
    #[error("cube holds {cube}, expected {writer} as the writer was created for")]
    LayoutMismatch {
        /// Layout the writer was created with.
        writer: RawFrameLayout,
        /// Layout of the cube passed in.
        cube: RawFrameLayout,
    },
}

/// Reads `adc_data.bin` frame by frame, never holding more than one frame.
///
/// The frame buffer is allocated at creation; [`AdcFileReader::next_frame`]
/// allocates nothing (unless the underlying reader does).
#[derive(Debug)]
pub struct AdcFileReader<R> {
    reader: R,
    layout: RawFrameLayout,
    frame_period_s: f64,
    buffer: Box<[u8]>,
    filled_bytes: usize,
    next_index: u64,
    at_end: bool,
    trailing_partial_bytes: usize,
}

impl<R: Read> AdcFileReader<R> {
    /// A reader of frames of `layout`, acquired every `frame_period_s` seconds
    /// (`frameCfg` periodicity).
    ///
    /// # Panics
    /// If `frame_period_s` is not finite and positive.
    pub fn new(reader: R, layout: RawFrameLayout, frame_period_s: f64) -> Self {
        assert!(
            frame_period_s.is_finite() && frame_period_s > 0.0,
            "frame period is {frame_period_s} s, expected a finite positive number"
        );
        Self {
            reader,
            layout,
            frame_period_s,
            buffer: vec![0; layout.frame_bytes()].into_boxed_slice(),
            filled_bytes: 0,
            next_index: 0,
            at_end: false,
            trailing_partial_bytes: 0,
        }
    }

    /// Reads the next whole frame into `cube`; `Ok(None)` at the end of the
    /// input, including when it ends inside a frame (see
    /// [`AdcFileReader::trailing_partial_bytes`]).
    pub fn next_frame(&mut self, cube: &mut RawCube) -> Result<Option<FrameInfo>, AdcReadError> {
        if cube.layout() != self.layout {
            return Err(AdcReadError::LayoutMismatch {
                reader: self.layout,
                cube: cube.layout(),
            });
        }
        if self.at_end {
            return Ok(None);
        }
        while self.filled_bytes < self.buffer.len() {
            match self.reader.read(&mut self.buffer[self.filled_bytes..]) {
                Ok(0) => {
                    self.at_end = true;
                    self.trailing_partial_bytes = self.filled_bytes;
                    return Ok(None);
                }
                Ok(read_bytes) => self.filled_bytes += read_bytes,
                Err(error) if error.kind() == ErrorKind::Interrupted => {}
                Err(error) => return Err(error.into()),
            }
        }
        self.filled_bytes = 0;
        decode_samples(&self.buffer, cube.as_mut_slice());
        let index = self.next_index;
        self.next_index += 1;
        Ok(Some(FrameInfo {
            index,
            // Exact for any realistic recording: f64 holds integers to 2^53.
            t_s: index as f64 * self.frame_period_s,
        }))
    }

    /// Bytes of an incomplete last frame that the end of the input cut off
    /// (0 until the end is reached, and when the input ended on a frame
    /// boundary). Conventions: such a frame is ignored with a warning; this is
    /// what the caller warns about.
    pub fn trailing_partial_bytes(&self) -> usize {
        self.trailing_partial_bytes
    }

    /// Whole frames returned so far.
    pub fn frames_read(&self) -> u64 {
        self.next_index
    }

    /// The layout the reader was created with.
    pub fn layout(&self) -> RawFrameLayout {
        self.layout
    }

    /// Gives the underlying reader back.
    pub fn into_inner(self) -> R {
        self.reader
    }
}

/// Writes `adc_data.bin` frame by frame.
///
/// The frame buffer is allocated at creation; [`AdcFileWriter::write_frame`]
/// allocates nothing (unless the underlying writer does). It does not flush:
/// take the writer back with [`AdcFileWriter::into_inner`] to flush it.
#[derive(Debug)]
pub struct AdcFileWriter<W> {
    writer: W,
    layout: RawFrameLayout,
    buffer: Box<[u8]>,
    frames_written: u64,
}

impl<W: Write> AdcFileWriter<W> {
    /// A writer of frames of `layout`.
    pub fn new(writer: W, layout: RawFrameLayout) -> Self {
        Self {
            writer,
            layout,
            buffer: vec![0; layout.frame_bytes()].into_boxed_slice(),
            frames_written: 0,
        }
    }

    /// Appends `cube` as the next frame.
    pub fn write_frame(&mut self, cube: &RawCube) -> Result<(), AdcWriteError> {
        if cube.layout() != self.layout {
            return Err(AdcWriteError::LayoutMismatch {
                writer: self.layout,
                cube: cube.layout(),
            });
        }
        encode_samples(cube.as_slice(), &mut self.buffer);
        self.writer.write_all(&self.buffer)?;
        self.frames_written += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.frames_written
    }

    /// Gives the underlying writer back.
    pub fn into_inner(self) -> W {
        self.writer
    }
}
