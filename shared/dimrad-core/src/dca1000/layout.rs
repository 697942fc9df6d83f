//! The shape of one raw ADC frame, validated once at start-up.

use std::fmt;

use thiserror::Error;

/// Most complex samples per chirp a layout accepts (far above what an
/// xWR16xx profile can sample; a larger value is a misparsed configuration).
pub const MAX_SAMPLES_PER_CHIRP: usize = 4096;
/// Most receive channels a layout accepts: the xWR16xx has four.
pub const MAX_RX_CHANNELS: usize = 4;
/// Most chirps per loop (TDM transmitters) a layout accepts: the xWR family
/// has at most three transmitters.
pub const MAX_TX_CHANNELS: usize = 3;
/// Most loops per frame a layout accepts: the limit of `frameCfg`.
pub const MAX_LOOPS: usize = 255;
/// Bytes of one complex sample in a capture: a 16-bit I and a 16-bit Q.
pub const BYTES_PER_COMPLEX_SAMPLE: usize = 4;

/// The dimensions of one raw ADC frame as the DCA1000 records it.
///
/// A frame is `loops` loops of `tx_channels` chirps (one per transmitter,
/// TDM), and each chirp carries `samples_per_chirp` complex samples from each
/// of `rx_channels` receivers. Built only through [`RawFrameLayout::new`], so
/// every layout in the program is one the codecs can handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RawFrameLayout {
    samples_per_chirp: usize,
    rx_channels: usize,
    tx_channels: usize,
    loops: usize,
}

/// Why [`RawFrameLayout::new`] rejected a set of dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum LayoutError {
    /// The samples per chirp are zero, one or above [`MAX_SAMPLES_PER_CHIRP`].
    #[error(
        "samples per chirp is {samples_per_chirp}, expected 2..={}",
        MAX_SAMPLES_PER_CHIRP
    )]
    SamplesPerChirpOutOfRange {
        /// The rejected value.
        samples_per_chirp: usize,
    },
    /// The samples per chirp are odd: the 2-lane LVDS format carries samples
    /// in pairs, so an odd count cannot be recorded.
    #[error(
        "samples per chirp is {samples_per_chirp}, expected an even number \
         (the 2-lane LVDS format carries samples in pairs)"
    )]
    OddSamplesPerChirp {
        /// The rejected value.
        samples_per_chirp: usize,
    },
    /// The receive channels are zero or above [`MAX_RX_CHANNELS`].
    #[error("RX channels is {rx_channels}, expected 1..={}", MAX_RX_CHANNELS)]
    RxChannelsOutOfRange {
        /// The rejected value.
        rx_channels: usize,
    },
    /// The chirps per loop are zero or above [`MAX_TX_CHANNELS`].
    #[error(
        "TX channels (chirps per loop) is {tx_channels}, expected 1..={}",
        MAX_TX_CHANNELS
    )]
    TxChannelsOutOfRange {
        /// The rejected value.
        tx_channels: usize,
    },
    /// The loops per frame are zero or above [`MAX_LOOPS`].
    #[error("loops per frame is {loops}, expected 1..={}", MAX_LOOPS)]
    LoopsOutOfRange {
        /// The rejected value.
        loops: usize,
    },
}

impl RawFrameLayout {
    /// Validates the dimensions of a frame: `samples_per_chirp` complex
    /// samples (even) from each of `rx_channels` receivers, `tx_channels`
    /// chirps per loop and `loops` loops per frame.
    pub fn new(
        samples_per_chirp: usize,
        rx_channels: usize,
        tx_channels: usize,
        loops: usize,
    ) -> Result<Self, LayoutError> {
        if !(2..=MAX_SAMPLES_PER_CHIRP).contains(&samples_per_chirp) {
            return Err(LayoutError::SamplesPerChirpOutOfRange { samples_per_chirp });
        }
        if !samples_per_chirp.is_multiple_of(2) {
            return Err(LayoutError::OddSamplesPerChirp { samples_per_chirp });
        }
        if !(1..=MAX_RX_CHANNELS).contains(&rx_channels) {
            return Err(LayoutError::RxChannelsOutOfRange { rx_channels });
        }
        if !(1..=MAX_TX_CHANNELS).contains(&tx_channels) {
            return Err(LayoutError::TxChannelsOutOfRange { tx_channels });
        }
        if !(1..=MAX_LOOPS).contains(&loops) {
            return Err(LayoutError::LoopsOutOfRange { loops });
        }
        Ok(Self {
            samples_per_chirp,
            rx_channels,
            tx_channels,
            loops,
        })
    }

    /// Complex samples per chirp and receiver (N_s).
    pub fn samples_per_chirp(&self) -> usize {
        self.samples_per_chirp
    }

    /// Receive channels recorded per chirp.
    pub fn rx_channels(&self) -> usize {
        self.rx_channels
    }

    /// Chirps per loop, one per TDM transmitter.
    pub fn tx_channels(&self) -> usize {
        self.tx_channels
    }

    /// Loops per frame.
    pub fn loops(&self) -> usize {
        self.loops
    }

    /// Chirps per frame, in transmission order.
    pub fn chirps_per_frame(&self) -> usize {
        self.tx_channels * self.loops
    }

    /// Virtual antennas of the TDM MIMO array (TX × RX).
    pub fn virtual_channels(&self) -> usize {
        self.tx_channels * self.rx_channels
    }

    /// Complex samples in one frame, over all chirps and receivers.
    pub fn complex_samples_per_frame(&self) -> usize {
        self.samples_per_chirp * self.rx_channels * self.chirps_per_frame()
    }

    /// Bytes of one frame in `adc_data.bin` and in the UDP stream.
    pub fn frame_bytes(&self) -> usize {
        self.complex_samples_per_frame() * BYTES_PER_COMPLEX_SAMPLE
    }

    /// The chirp (in transmission order) and receiver that make up virtual
    /// channel `k` = `rx_channels` · tx + rx in loop `loop_index`.
    ///
    /// # Panics
    /// If `loop_index` or `k` is out of range for this layout.
    pub fn chirp_of_virtual_channel(&self, loop_index: usize, k: usize) -> (usize, usize) {
        assert!(
            loop_index < self.loops,
            "loop {loop_index} out of range for {} loops",
            self.loops
        );
        assert!(
            k < self.virtual_channels(),
            "virtual channel {k} out of range for {} virtual channels",
            self.virtual_channels()
        );
        let tx = k / self.rx_channels;
        let rx = k % self.rx_channels;
        (loop_index * self.tx_channels + tx, rx)
    }
}

/// Reads like the dimensions in an error message: `144 samples × 4 RX × 16 chirps`.
impl fmt::Display for RawFrameLayout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples × {} RX × {} chirps",
            self.samples_per_chirp,
            self.rx_channels,
            self.chirps_per_frame()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_sizes_follow_the_dimensions() {
        let layout = RawFrameLayout::new(144, 4, 2, 8).unwrap();
        assert_eq!(layout.chirps_per_frame(), 16);
        assert_eq!(layout.virtual_channels(), 8);
        assert_eq!(layout.complex_samples_per_frame(), 144 * 4 * 16);
        assert_eq!(layout.frame_bytes(), 36_864);
        assert_eq!(layout.to_string(), "144 samples × 4 RX × 16 chirps");
    }

    #[test]
    fn zeros_odd_and_absurd_sizes_are_rejected() {
        use LayoutError::*;
        let cases = [
            (
                (0, 4, 2, 8),
                SamplesPerChirpOutOfRange {
                    samples_per_chirp: 0,
                },
            ),
            (
                (4098, 4, 2, 8),
                SamplesPerChirpOutOfRange {
                    samples_per_chirp: 4098,
                },
            ),
            (
                (143, 4, 2, 8),
                OddSamplesPerChirp {
                    samples_per_chirp: 143,
                },
            ),
            ((144, 0, 2, 8), RxChannelsOutOfRange { rx_channels: 0 }),
            ((144, 5, 2, 8), RxChannelsOutOfRange { rx_channels: 5 }),
            ((144, 4, 0, 8), TxChannelsOutOfRange { tx_channels: 0 }),
            ((144, 4, 4, 8), TxChannelsOutOfRange { tx_channels: 4 }),
            ((144, 4, 2, 0), LoopsOutOfRange { loops: 0 }),
            ((144, 4, 2, 256), LoopsOutOfRange { loops: 256 }),
        ];
        for ((samples, rx, tx, loops), expected) in cases {
            assert_eq!(RawFrameLayout::new(samples, rx, tx, loops), Err(expected));
        }
        assert_eq!(
            OddSamplesPerChirp {
                samples_per_chirp: 143
            }
            .to_string(),
            "samples per chirp is 143, expected an even number \
             (the 2-lane LVDS format carries samples in pairs)"
        );
    }

    #[test]
    fn virtual_channel_k_is_rx_channels_times_tx_plus_rx() {
        let layout = RawFrameLayout::new(4, 4, 2, 3).unwrap();
        assert_eq!(layout.chirp_of_virtual_channel(0, 0), (0, 0));
        assert_eq!(layout.chirp_of_virtual_channel(0, 3), (0, 3));
        assert_eq!(layout.chirp_of_virtual_channel(0, 4), (1, 0));
        assert_eq!(layout.chirp_of_virtual_channel(2, 7), (5, 3));
    }
}
