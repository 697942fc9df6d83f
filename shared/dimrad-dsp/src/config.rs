//! Every threshold and size of the chain, with documented defaults; the
//! `[dsp]` section of `config/dimrad.toml` deserialises into [`DspConfig`].

use dimrad_core::settings::{check_positive, check_power_of_two, check_range, InvalidSetting};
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
    /// Whether the chain keeps the buffers of its diagnostic outputs (the
    /// full 3D-FFT path and the range–angle heat map,
    /// `crate::DspChain::process_full` and `range_angle_map`). Default
    /// false: the live and replayed chains use neither, and the buffers
    /// (over 1 MiB for the shipped profile, all of it locked where memory
    /// is locked) are not made.
    pub diagnostics: bool,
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
            diagnostics: false,
        }
    }
}

/// Largest range FFT: 16384 bins (the IWR1642 takes at most 1024 samples per chirp).
pub const MAX_RANGE_FFT_SIZE: usize = 16_384;
/// Largest angle FFT: 4096 bins over at most 8 virtual channels.
pub const MAX_ANGLE_FFT_SIZE: usize = 4096;
/// Largest target list.
pub const MAX_TARGETS: usize = 4096;

impl DspConfig {
    /// Checks every key's range (before anything is sized from it); the
    /// error names the key below `[dsp]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if self.range_fft_size != 0 {
            check_range("range_fft_size", self.range_fft_size, 1, MAX_RANGE_FFT_SIZE)?;
        }
        check_power_of_two("angle_fft_size", self.angle_fft_size, 2, MAX_ANGLE_FFT_SIZE)?;
        check_range("min_range_m", self.min_range_m, 0.0, 1000.0)?;
        if self.max_range_m.is_nan() || self.max_range_m <= self.min_range_m {
            return Err(InvalidSetting::new(
                "max_range_m",
                self.max_range_m,
                format!("more than min_range_m ({}), or inf", self.min_range_m),
            ));
        }
        check_range(
            "range_sidelobe_db",
            self.range_sidelobe_db,
            0.0,
            f32::INFINITY,
        )?;
        check_range("angle_threshold_db", self.angle_threshold_db, -100.0, 100.0)?;
        check_range(
            "angle_dynamic_range_db",
            self.angle_dynamic_range_db,
            0.0,
            200.0,
        )?;
        check_positive("max_targets", self.max_targets, MAX_TARGETS)?;
        self.range_cfar
            .validate()
            .map_err(|error| error.within("range_cfar"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_in_range() {
        DspConfig::default().validate().unwrap();
    }

    #[test]
    fn an_angle_fft_size_that_is_no_power_of_two_is_refused() {
        let config = DspConfig {
            angle_fft_size: 3,
            ..DspConfig::default()
        };
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "angle_fft_size = 3: expected a power of two from 2 to 4096"
        );
    }

    #[test]
    fn cfar_keys_out_of_range_are_named_below_range_cfar() {
        let mut config = DspConfig::default();
        config.range_cfar.os_rank = 1.5;
        assert_eq!(
            config.validate().unwrap_err().to_string(),
            "range_cfar.os_rank = 1.5: expected 0 to 1"
        );
        config.range_cfar.os_rank = 0.5;
        config.range_cfar.threshold_db = f32::NAN;
        assert!(config
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("range_cfar.threshold_db = NaN"));
    }

    #[test]
    fn max_range_must_exceed_min_range() {
        let config = DspConfig {
            min_range_m: 2.0,
            max_range_m: 1.0,
            ..DspConfig::default()
        };
        assert!(config.validate().unwrap_err().key == "max_range_m");
    }
}
