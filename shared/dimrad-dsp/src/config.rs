//! Every threshold and size of the chain, with documented defaults; the
//! `[dsp]` section of `config/dimrad.toml` deserialises into [`DspConfig`].

use serde::Deserialize;

use crate::cfar::CfarConfig;
use crate::window::WindowKind;

/// The tunable parameters of [`crate::DspChain`]. Missing keys take their
/// defaults; unknown keys are rejected so that a misspelt key is not silently
/// ignored.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DspConfig {
    /// Window applied to each chirp's samples before the range FFT.
    /// Default: Hann (−31 dB sidelobes, main lobe twice as wide as
    /// rectangular, so two equal targets resolve from about 2 range
    /// resolutions apart).
    pub range_window: WindowKind,
    /// Range FFT size; at least the samples per chirp, the samples are zero
    /// padded to it. 0 (the default) selects the next power of two at or
    /// above the samples per chirp (256 for 144 samples).
    pub range_fft_size: usize,
    /// Angle FFT size over the virtual channels (zero padded), at least the
    /// number of virtual channels. Default 64: 8× zero padding of the
    /// 8-channel array, a bin every 2/64 in sin θ (1.8° at boresight) before
    /// interpolation.
    pub angle_fft_size: usize,
    /// Nearest range searched for targets, m. Default 0.2: the first bins
    /// hold the DC offset and the TX-to-RX leakage.
    pub min_range_m: f64,
    /// Farthest range searched for targets, m; capped at the profile's
    /// maximum range. Default `inf` (no cap beyond the profile's).
    pub max_range_m: f64,
    /// CFAR on the range profile accumulated over the virtual channels.
    pub range_cfar: CfarConfig,
    /// A range peak is taken for a sidelobe and dropped when a cell within
    /// the CFAR window (guard + training cells on each side) is more than
    /// this many dB stronger. Default 25 dB: Hann's first sidelobe is 31 dB
    /// down, so its sidelobes are dropped with margin for noise, while
    /// neighbouring stair corners of similar strength are kept. For the
    /// rectangular window (−13 dB sidelobes) about 10 dB drops those too;
    /// `inf` disables the check.
    pub range_sidelobe_db: f32,
    /// An angle peak must exceed the range CFAR's noise estimate at its range
    /// bin (the expected noise power of an angle bin) by this much, dB.
    /// Default 10 dB: a single-look false-alarm probability of e⁻¹⁰ ≈ 4.5e-5
    /// per independent angle cell.
    pub angle_threshold_db: f32,
    /// An angle peak must be within this many dB of the strongest angle peak
    /// at the same range bin. Default 10 dB: below the −13 dB first sidelobe
    /// of the unwindowed 8-channel array, so sidelobes are not reported.
    pub angle_dynamic_range_db: f32,
    /// Capacity of the target list; targets beyond it are counted, not kept.
    /// Default 32.
    pub max_targets: usize,
}

impl Default for DspConfig {
    fn default() -> Self {
        Self {
            range_window: WindowKind::Hann,
            range_fft_size: 0,
            angle_fft_size: 64,
            min_range_m: 0.2,
            max_range_m: f64::INFINITY,
            range_cfar: CfarConfig::default(),
            range_sidelobe_db: 25.0,
            angle_threshold_db: 10.0,
            angle_dynamic_range_db: 10.0,
            max_targets: 32,
        }
    }
}
