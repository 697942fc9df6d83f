//! The whole chain, built once from the radar and DSP configurations, then
//! run frame after frame without allocating.

use dimrad_core::dca1000::{RawCubeView, RawFrameLayout};
use dimrad_core::radar_config::{
    RadarConfig, RawLayoutError, SDK_SPEED_OF_LIGHT_M_PER_S, VIRTUAL_CHANNELS,
};
use num_complex::Complex;
use rustfft::FftPlanner;
use thiserror::Error;

use crate::angle::AngleFft;
use crate::cfar::CfarConfigError;
use crate::config::DspConfig;
use crate::detect::{Detector, RangeAxis};
use crate::interp::to_db;
use crate::range_fft::RangeFft;
use crate::stationary::{sum_loops, DopplerCompensation, RangeDoppler};
use crate::targets::TargetList;
use crate::tdm::TdmPhaseStep;

/// Why [`DspChain::new`] rejected a pair of configurations.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum DspBuildError {
    /// The radar configuration has no raw ADC frame layout.
    #[error("radar configuration: {0}")]
    RawLayout(#[from] RawLayoutError),
    /// More virtual channels than compRangeBiasAndRxChanPhase describes.
    #[error("{channels} virtual channels, the chain handles at most {VIRTUAL_CHANNELS}")]
    TooManyVirtualChannels {
        /// TX slots × RX channels of the profile.
        channels: usize,
    },
    /// Two chirps of one loop use the same transmitter, so the virtual array
    /// has two channels in one place.
    #[error("transmitter TX{} is used by two chirps of a loop", tx + 1)]
    RepeatedTransmitter {
        /// The repeated transmitter, 0 = TX1.
        tx: usize,
    },
    /// `range_fft_size` is below the samples per chirp.
    #[error(
        "range_fft_size is {size}, expected 0 (auto) or at least the {samples} samples per chirp"
    )]
    RangeFftTooSmall {
        /// The configured size.
        size: usize,
        /// Samples per chirp of the profile.
        samples: usize,
    },
    /// `angle_fft_size` is below the virtual channels.
    #[error("angle_fft_size is {size}, expected at least the {channels} virtual channels")]
    AngleFftTooSmall {
        /// The configured size.
        size: usize,
        /// Virtual channels of the profile.
        channels: usize,
    },
    /// `min_range_m`..`max_range_m` contains no range bin with two
    /// neighbours inside the profile's range.
    #[error("range window {min_range_m} m..{max_range_m} m holds no range bin of this profile")]
    EmptyRangeWindow {
        /// The configured nearest range, m.
        min_range_m: f64,
        /// The configured farthest range, m.
        max_range_m: f64,
    },
    /// A threshold in dB is NaN or −∞.
    #[error("{key} is {value_db} dB, expected a number (or inf)")]
    ThresholdNotFinite {
        /// The configuration key.
        key: &'static str,
        /// The rejected value.
        value_db: f32,
    },
    /// The range CFAR configuration is invalid.
    #[error("range_cfar: {0}")]
    RangeCfar(#[from] CfarConfigError),
}

/// A diagnostic output was asked of a chain built without its buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error(
    "the DSP chain was built without diagnostics: the full 3D-FFT path and the range–angle \
     map need [dsp] diagnostics = true"
)]
pub struct DiagnosticsOff;

/// The buffers that serve only the diagnostic outputs (the full 3D-FFT
/// path and the range–angle heat map; over 1 MiB for the shipped
/// profile): made with the chain when [`DspConfig::diagnostics`] asks.
#[derive(Debug)]
struct Diagnostics {
    range_doppler: RangeDoppler,
    /// Full path: `[Doppler bin][range bin][angle bin]`.
    range_doppler_angle: Box<[Complex<f32>]>,
    /// Heat map spectra `[range bin][angle bin]` and powers `[range bin][column]`.
    heat_spectra: Box<[Complex<f32>]>,
    heat_power_db: Box<[f32]>,
}

/// Raw ADC cube → stationary target list (the paper's DSP subsystem,
/// Sec. II-B), with every plan, window and buffer made in
/// [`DspChain::new`].
///
/// [`DspChain::process`] is the fast path: it sums the loops (the
/// zero-Doppler bin, by linearity), runs one range FFT per virtual channel
/// and detects on that slice; the first half of the loops, summed and
/// transformed the same way, gives each detected bin its TDM phase step
/// ([`crate::tdm`]). [`DspChain::process_full`] computes the full
/// range–Doppler–angle cube and detects on its zero-Doppler slice: the
/// same targets, at the cost of the whole 3D FFT; it and the other
/// diagnostic outputs need a chain built with [`DspConfig::diagnostics`].
/// Neither path allocates.
///
/// ```
/// use dimrad_core::radar_config::RadarConfig;
/// use dimrad_core::dca1000::RawCube;
/// use dimrad_dsp::{DspChain, DspConfig};
///
/// let radar = RadarConfig::parse(include_str!("../../../config/iwr1642_dimrad.cfg"), "radar.cfg")?;
/// let mut chain = DspChain::new(&radar, &DspConfig::default())?;
/// let cube = RawCube::new(radar.raw_frame_layout()?);
/// let targets = chain.process(cube.view(), None);
/// assert!(targets.is_empty()); // an all-zero frame has no target
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct DspChain {
    layout: RawFrameLayout,
    /// Array position (virtual channel k = N_rx·tx + rx) of `[slot][rx]`.
    position: Box<[usize]>,
    range_fft: RangeFft,
    compensation: DopplerCompensation,
    /// Loop sum, `[slot][rx][sample]`.
    loop_sum: Box<[Complex<f32>]>,
    /// Stationary slice, `[array position][range bin]`.
    slice: Box<[Complex<f32>]>,
    /// The TDM phase step's correction; `None` for one TX slot or loop.
    tdm: Option<TdmPhaseStep>,
    /// Sum of the early half's loops, as `loop_sum`.
    early_sum: Box<[Complex<f32>]>,
    /// The early half's slice, as `slice` (empty without `tdm`).
    early_slice: Box<[Complex<f32>]>,
    /// Only with [`DspConfig::diagnostics`].
    diagnostics: Option<Box<Diagnostics>>,
    detector: Detector,
}

impl DspChain {
    /// Builds the chain for frames of `radar` with the parameters `config`
    /// (allocates everything the chain will use: the diagnostic outputs'
    /// buffers only if `config.diagnostics`).
    pub fn new(radar: &RadarConfig, config: &DspConfig) -> Result<Self, DspBuildError> {
        let layout = radar.raw_frame_layout()?;
        let derived = radar.derived();
        let channels = layout.virtual_channels();
        if channels > VIRTUAL_CHANNELS {
            return Err(DspBuildError::TooManyVirtualChannels { channels });
        }
        let position = array_positions(radar.tx_order(), layout.rx_channels())?;
        let samples = layout.samples_per_chirp();
        let range_bins = match config.range_fft_size {
            0 => samples.next_power_of_two(),
            size if size < samples => {
                return Err(DspBuildError::RangeFftTooSmall { size, samples })
            }
            size => size,
        };
        if config.angle_fft_size < channels {
            return Err(DspBuildError::AngleFftTooSmall {
                size: config.angle_fft_size,
                channels,
            });
        }
        for (key, value_db) in [
            ("angle_threshold_db", config.angle_threshold_db),
            ("angle_dynamic_range_db", config.angle_dynamic_range_db),
            ("range_sidelobe_db", config.range_sidelobe_db),
        ] {
            if value_db.is_nan() || value_db == f32::NEG_INFINITY {
                return Err(DspBuildError::ThresholdNotFinite { key, value_db });
            }
        }
        let axis = range_axis(radar, config, range_bins)?;

        let mut planner = FftPlanner::new();
        let gains: Vec<Complex<f32>> = radar.compensation().rx_channel_phase[..channels]
            .iter()
            .map(|gain| Complex::new(gain.re as f32, gain.im as f32))
            .collect();
        let window = config.range_window.coefficients(samples);
        let range_fft = RangeFft::new(&mut planner, range_bins, &window, &gains);
        let detector = Detector::new(&mut planner, axis, channels, range_bins, config)?;
        let angle_bins = config.angle_fft_size;
        let zeros = |len: usize| vec![Complex::new(0.0, 0.0); len].into_boxed_slice();
        let tdm = TdmPhaseStep::new(&position, layout.rx_channels(), layout.loops());
        let loop_len = layout.tx_channels() * layout.rx_channels() * samples;
        let (early_sum, early_slice) = match tdm {
            Some(_) => (zeros(loop_len), zeros(channels * range_bins)),
            None => (zeros(0), zeros(0)),
        };
        Ok(Self {
            layout,
            position,
            range_fft,
            compensation: DopplerCompensation::new(
                layout.chirps_per_frame(),
                derived.chirp_period_s,
                derived.wavelength_m,
            ),
            loop_sum: zeros(loop_len),
            slice: zeros(channels * range_bins),
            tdm,
            early_sum,
            early_slice,
            diagnostics: config.diagnostics.then(|| {
                Box::new(Diagnostics {
                    range_doppler: RangeDoppler::new(&mut planner, layout, range_bins),
                    range_doppler_angle: zeros(layout.loops() * range_bins * angle_bins),
                    heat_spectra: zeros(range_bins * angle_bins),
                    heat_power_db: vec![0.0; range_bins * angle_bins].into_boxed_slice(),
                })
            }),
            detector,
        })
    }

    /// The fast path: detects the stationary targets of `cube` (read in
    /// place: a [`RawCubeView`] of a frame in shared memory is processed
    /// without a copy).
    ///
    /// `host_radial_velocity_mps` is the rate at which the range to a
    /// stationary point changes because the radar itself moves (m/s,
    /// positive = range increasing, the sign of target velocities in
    /// conventions §2; the negative of the radar's velocity along the line
    /// of sight). With `Some(v)`, points at radial velocity v add coherently
    /// instead of points at rest. Allocates nothing.
    ///
    /// # Panics
    /// If `cube` has another layout than the configuration's.
    pub fn process(
        &mut self,
        cube: RawCubeView<'_>,
        host_radial_velocity_mps: Option<f32>,
    ) -> &TargetList {
        self.check_layout(cube);
        let compensation = self.compensation.phasors(host_radial_velocity_mps);
        let samples = self.layout.samples_per_chirp();
        sum_loops(cube, self.layout.loops(), compensation, &mut self.loop_sum);
        slice_of_loop_sum(
            &mut self.range_fft,
            &self.position,
            samples,
            &self.loop_sum,
            &mut self.slice,
        );
        if let Some(tdm) = &self.tdm {
            sum_loops(cube, tdm.early_loops(), compensation, &mut self.early_sum);
            slice_of_loop_sum(
                &mut self.range_fft,
                &self.position,
                samples,
                &self.early_sum,
                &mut self.early_slice,
            );
        }
        self.detector.run(
            &self.slice,
            self.tdm.as_ref().map(|tdm| (tdm, &*self.early_slice)),
        );
        &self.detector.targets
    }

    /// The full path: range FFT of every chirp, Doppler FFT over the loops,
    /// angle FFT at every range and Doppler bin; then the same detection on
    /// the zero-Doppler slice as [`DspChain::process`]. For diagnostics and
    /// to check the fast path (a chain built with
    /// [`DspConfig::diagnostics`]). Allocates nothing.
    ///
    /// # Panics
    /// If `cube` has another layout than the configuration's.
    pub fn process_full(
        &mut self,
        cube: RawCubeView<'_>,
        host_radial_velocity_mps: Option<f32>,
    ) -> Result<&TargetList, DiagnosticsOff> {
        self.check_layout(cube);
        let diagnostics = self.diagnostics.as_deref_mut().ok_or(DiagnosticsOff)?;
        let compensation = self.compensation.phasors(host_radial_velocity_mps);
        diagnostics
            .range_doppler
            .compute(cube, compensation, &mut self.range_fft, &self.position);
        let map = diagnostics.range_doppler.map();
        let (bins, loops) = (self.range_fft.size(), self.layout.loops());
        self.detector.angle_fft.transform_into(
            &mut diagnostics.range_doppler_angle,
            |index, channel| {
                let (doppler, bin) = (index / bins, index % bins);
                map[(channel * bins + bin) * loops + doppler]
            },
        );
        diagnostics.range_doppler.zero_doppler_into(&mut self.slice);
        if let Some(tdm) = &self.tdm {
            diagnostics
                .range_doppler
                .leading_loops_into(tdm.early_loops(), &mut self.early_slice);
        }
        self.detector.run(
            &self.slice,
            self.tdm.as_ref().map(|tdm| (tdm, &*self.early_slice)),
        );
        Ok(&self.detector.targets)
    }

    /// Whether the chain was built with the diagnostic outputs' buffers.
    pub fn has_diagnostics(&self) -> bool {
        self.diagnostics.is_some()
    }

    /// The targets of the last processed frame, strongest first.
    pub fn targets(&self) -> &TargetList {
        &self.detector.targets
    }

    /// Range bins (the range FFT size).
    pub fn range_bins(&self) -> usize {
        self.range_fft.size()
    }

    /// Angle bins (the angle FFT size).
    pub fn angle_bins(&self) -> usize {
        self.detector.angle_fft.size()
    }

    /// The range of a (fractional) range bin, m, after the range-bias
    /// compensation: bin · f_s·c / (2·S·N_fft) − bias, with the SDK's c.
    pub fn range_of_bin_m(&self, bin: f64) -> f64 {
        self.detector.axis.range_m(bin)
    }

    /// Diagnostics: the last frame's range profile, the stationary slice's
    /// power summed over the virtual channels, one value per range bin.
    pub fn range_profile(&self) -> &[f32] {
        &self.detector.profile
    }

    /// Diagnostics: range bins of the last frame that passed the range CFAR
    /// as peaks (each then searched in angle).
    pub fn range_detections(&self) -> usize {
        self.detector.range_detections
    }

    /// Diagnostics: the last frame's stationary slice, complex,
    /// `[virtual channel][range bin]`.
    pub fn stationary_slice(&self) -> &[Complex<f32>] {
        &self.slice
    }

    /// Diagnostics of [`DspChain::process_full`]: the range–Doppler map,
    /// `[virtual channel][range bin][Doppler bin]`, Doppler bins in FFT order.
    pub fn range_doppler_map(&self) -> Result<&[Complex<f32>], DiagnosticsOff> {
        let diagnostics = self.diagnostics.as_deref().ok_or(DiagnosticsOff)?;
        Ok(diagnostics.range_doppler.map())
    }

    /// Diagnostics of [`DspChain::process_full`]: the range–Doppler–angle
    /// cube, `[Doppler bin][range bin][angle bin]`, both in FFT order.
    pub fn range_doppler_angle(&self) -> Result<&[Complex<f32>], DiagnosticsOff> {
        let diagnostics = self.diagnostics.as_deref().ok_or(DiagnosticsOff)?;
        Ok(&diagnostics.range_doppler_angle)
    }

    /// Diagnostics: the range–angle heat map of the last frame's stationary
    /// slice (an angle FFT at every range bin). Allocates nothing.
    pub fn range_angle_map(&mut self) -> Result<RangeAngleMap<'_>, DiagnosticsOff> {
        let diagnostics = self.diagnostics.as_deref_mut().ok_or(DiagnosticsOff)?;
        let bins = self.range_fft.size();
        let slice = &self.slice;
        let angle_fft = &mut self.detector.angle_fft;
        angle_fft.transform_into(&mut diagnostics.heat_spectra, |bin, channel| {
            slice[channel * bins + bin]
        });
        let angle_bins = angle_fft.size();
        for (powers, spectrum) in diagnostics
            .heat_power_db
            .chunks_exact_mut(angle_bins)
            .zip(diagnostics.heat_spectra.chunks_exact(angle_bins))
        {
            for (column, power_db) in powers.iter_mut().enumerate() {
                let power = spectrum[angle_fft.bin_of_column(column)].norm_sqr();
                *power_db = to_db(power);
            }
        }
        Ok(RangeAngleMap {
            power_db: &diagnostics.heat_power_db,
            angle_fft: &self.detector.angle_fft,
            axis: self.detector.axis,
        })
    }

    fn check_layout(&self, cube: RawCubeView<'_>) {
        assert!(
            cube.layout() == self.layout,
            "cube holds {}, the chain was built for {}",
            cube.layout(),
            self.layout
        );
    }
}

/// The range–angle heat map of a stationary slice: power in dB per range
/// bin (rows) and angle column (column 0 = −90°, N/2 = boresight, rising θ).
#[derive(Debug, Clone, Copy)]
pub struct RangeAngleMap<'a> {
    power_db: &'a [f32],
    angle_fft: &'a AngleFft,
    axis: RangeAxis,
}

impl RangeAngleMap<'_> {
    /// Angle columns per row.
    pub fn angle_bins(&self) -> usize {
        self.angle_fft.size()
    }

    /// Range rows.
    pub fn range_bins(&self) -> usize {
        self.power_db.len() / self.angle_bins()
    }

    /// Power at range bin `range_bin` and angle column `column`, dB.
    pub fn power_db(&self, range_bin: usize, column: usize) -> f32 {
        self.power_db[range_bin * self.angle_bins() + column]
    }

    /// The whole map, row-major `[range bin][angle column]`, dB.
    pub fn as_slice(&self) -> &[f32] {
        self.power_db
    }

    /// Range of row `range_bin`, m.
    pub fn range_m(&self, range_bin: usize) -> f64 {
        self.axis.range_m(range_bin as f64)
    }

    /// Angle θ of column `column`, rad.
    pub fn angle_rad(&self, column: usize) -> f32 {
        self.angle_fft
            .angle_rad(self.angle_fft.bin_of_column(column) as f32)
    }
}

/// The range FFT of each virtual channel's `loop_sum` (`[slot][rx][sample]`)
/// into `slice` (`[array position][range bin]`).
fn slice_of_loop_sum(
    range_fft: &mut RangeFft,
    position: &[usize],
    samples_per_chirp: usize,
    loop_sum: &[Complex<f32>],
    slice: &mut [Complex<f32>],
) {
    let bins = range_fft.size();
    for (index, samples) in loop_sum.chunks_exact(samples_per_chirp).enumerate() {
        let channel = position[index];
        let out = &mut slice[channel * bins..(channel + 1) * bins];
        range_fft.load(channel, samples.iter().copied(), out);
    }
    range_fft.transform(slice);
}

/// Array position N_rx · rank(tx) + rx of each `[slot][rx]`, with the
/// transmitters ranked by their index (TX1 first, conventions §2).
fn array_positions(tx_order: &[usize], rx_channels: usize) -> Result<Box<[usize]>, DspBuildError> {
    let mut positions = Vec::with_capacity(tx_order.len() * rx_channels);
    for (slot, &tx) in tx_order.iter().enumerate() {
        if tx_order[..slot].contains(&tx) {
            return Err(DspBuildError::RepeatedTransmitter { tx });
        }
        let rank = tx_order.iter().filter(|&&other| other < tx).count();
        positions.extend((0..rx_channels).map(|rx| rank * rx_channels + rx));
    }
    Ok(positions.into_boxed_slice())
}

/// Metres per bin and the searched bins of `config`'s range window.
fn range_axis(
    radar: &RadarConfig,
    config: &DspConfig,
    range_bins: usize,
) -> Result<RangeAxis, DspBuildError> {
    let derived = radar.derived();
    let bin_m = derived.sample_rate_hz * SDK_SPEED_OF_LIGHT_M_PER_S
        / (2.0 * derived.slope_hz_per_s * range_bins as f64);
    let bias_m = radar.compensation().range_bias_m;
    let empty = DspBuildError::EmptyRangeWindow {
        min_range_m: config.min_range_m,
        max_range_m: config.max_range_m,
    };
    let max_range_m = config.max_range_m.min(derived.max_range_m);
    let first = ((config.min_range_m + bias_m) / bin_m).ceil().max(1.0);
    let last = ((max_range_m + bias_m) / bin_m)
        .floor()
        .min((range_bins - 2) as f64);
    if first.is_nan() || last.is_nan() || first > last {
        return Err(empty);
    }
    Ok(RangeAxis {
        bin_m,
        bias_m,
        first_bin: first as usize,
        last_bin: last as usize,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PROFILE: &str = include_str!("../../../config/iwr1642_dimrad.cfg");

    fn radar() -> RadarConfig {
        RadarConfig::parse(PROFILE, "iwr1642_dimrad.cfg").unwrap()
    }

    #[test]
    fn the_table_i_profile_gets_256_range_bins_of_2_34_cm() {
        let chain = DspChain::new(&radar(), &DspConfig::default()).unwrap();
        assert_eq!(chain.range_bins(), 256);
        assert_eq!(chain.angle_bins(), 64);
        assert!((chain.range_of_bin_m(1.0) - 6.0 / 256.0).abs() < 1e-12);
        assert_eq!(chain.detector.axis.first_bin, 9); // 0.2 m / 2.34 cm = 8.5
        assert_eq!(chain.detector.axis.last_bin, 254);
    }

    #[test]
    fn invalid_configurations_are_rejected_with_their_reason() {
        let build = |config: DspConfig| DspChain::new(&radar(), &config).unwrap_err();
        assert_eq!(
            build(DspConfig {
                range_fft_size: 100,
                ..DspConfig::default()
            }),
            DspBuildError::RangeFftTooSmall {
                size: 100,
                samples: 144
            }
        );
        assert_eq!(
            build(DspConfig {
                angle_fft_size: 4,
                ..DspConfig::default()
            }),
            DspBuildError::AngleFftTooSmall {
                size: 4,
                channels: 8
            }
        );
        assert!(matches!(
            build(DspConfig {
                min_range_m: 7.0,
                ..DspConfig::default()
            }),
            DspBuildError::EmptyRangeWindow { .. }
        ));
        assert!(matches!(
            build(DspConfig {
                angle_threshold_db: f32::NAN,
                ..DspConfig::default()
            }),
            DspBuildError::ThresholdNotFinite {
                key: "angle_threshold_db",
                ..
            }
        ));
        let repeated = PROFILE.replace("chirpCfg 1 1 0 0 0 0 0 2", "chirpCfg 1 1 0 0 0 0 0 1");
        let radar = RadarConfig::parse(&repeated, "repeated.cfg").unwrap();
        assert_eq!(
            DspChain::new(&radar, &DspConfig::default()).unwrap_err(),
            DspBuildError::RepeatedTransmitter { tx: 0 }
        );
    }

    #[test]
    fn transmitters_are_placed_by_index_not_by_slot() {
        assert_eq!(&*array_positions(&[0, 1], 2).unwrap(), &[0, 1, 2, 3]);
        assert_eq!(&*array_positions(&[1, 0], 2).unwrap(), &[2, 3, 0, 1]);
    }
}
