//! Radar parameters derived from a [`RadarConfig`] with the standard FMCW
//! relations.

use super::RadarConfig;

/// Speed of light used for every range and velocity scale derived from a
/// configuration, m/s.
///
/// The mmWave SDK computes its range and Doppler steps with 3e8, so bins the
/// host computes and points the chip reports share one scale; the paper's
/// 4.17 cm range resolution (Table I) needs it too.
pub const SDK_SPEED_OF_LIGHT_M_PER_S: f64 = 3.0e8;

/// Exact speed of light, m/s: for propagating simulated waves, not for
/// quantities that must match the SDK's.
pub const PHYSICAL_SPEED_OF_LIGHT_M_PER_S: f64 = 299_792_458.0;

/// The 3 dB beam width of an N-element λ/2 array is about this many radians
/// divided by N.
const ANGULAR_RESOLUTION_RAD_TIMES_N: f64 = 1.78;

/// Radar parameters of a configuration, in SI units; serialises with the
/// JSON keys of conventions §4.3 (`dimrad cfg FILE --json`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DerivedParams {
    /// Frequency at the start of the ramp f₀, Hz.
    pub start_frequency_hz: f64,
    /// Frequency at the end of the ramp, f₀ + S · rampEndTime, Hz.
    pub sweep_end_frequency_hz: f64,
    /// Frequency slope S, Hz/s.
    pub slope_hz_per_s: f64,
    /// ADC sample rate f_s, Hz.
    pub sample_rate_hz: f64,
    /// Wavelength at the start frequency, c / f₀, m.
    pub wavelength_m: f64,
    /// Bandwidth swept while the ADC samples, B = S · N_s / f_s, Hz.
    pub sampled_bandwidth_hz: f64,
    /// c / (2B), m.
    pub range_resolution_m: f64,
    /// f_s · c / (2S) for complex sampling, half of it for real, m.
    pub max_range_m: f64,
    /// ADC start time after the ramp starts, s.
    pub adc_start_time_s: f64,
    /// Ramp duration, s.
    pub ramp_end_time_s: f64,
    /// Idle time between ramps, s.
    pub idle_time_s: f64,
    /// T_ch = idleTime + rampEndTime, s.
    pub chirp_period_s: f64,
    /// The paper's c / (2 f₀ T_ch N_P), without the TDM factor, m/s.
    pub velocity_resolution_paper_mps: f64,
    /// λ / (2 · N_tx · T_ch · N_loops): the same TX repeats every N_tx · T_ch, m/s.
    pub velocity_resolution_tdm_mps: f64,
    /// Largest unambiguous radial speed, λ / (4 · N_tx · T_ch), m/s.
    pub max_velocity_tdm_mps: f64,
    /// Distinct transmitters used by the frame's chirps.
    pub tx_channels: u32,
    /// Receivers enabled in channelCfg.
    pub rx_channels: u32,
    /// N_A = tx_channels · rx_channels.
    pub virtual_antennas: u32,
    /// 1.78 / N_A, rad.
    pub angular_resolution_rad: f64,
    /// 1.78 / N_A in degrees.
    pub angular_resolution_deg: f64,
    /// ADC samples per chirp N_s.
    pub samples_per_chirp: u32,
    /// Loops per frame N_P.
    pub loops: u32,
    /// (chirpEndIdx − chirpStartIdx + 1) · numLoops.
    pub chirps_per_frame: u32,
    /// Frame period, s.
    pub frame_period_s: f64,
    /// Bytes of one frame of raw ADC data: N_s · N_rx · bytes per sample · chirps.
    pub raw_frame_bytes: u64,
}

impl RadarConfig {
    /// The radar parameters of this configuration; cheap, no validation needed
    /// because [`RadarConfig::parse`] has done it.
    pub fn derived(&self) -> DerivedParams {
        let c = SDK_SPEED_OF_LIGHT_M_PER_S;
        let profile = self.profile();
        let frame = self.frame();

        let start_frequency_hz = profile.start_frequency_ghz * 1e9;
        let slope_hz_per_s = profile.freq_slope_mhz_per_us * 1e12;
        let sample_rate_hz = f64::from(profile.dig_out_sample_rate_ksps) * 1e3;
        let samples_per_chirp = profile.num_adc_samples;
        let ramp_end_time_s = profile.ramp_end_time_us * 1e-6;
        let idle_time_s = profile.idle_time_us * 1e-6;
        let chirp_period_s = idle_time_s + ramp_end_time_s;
        let wavelength_m = c / start_frequency_hz;

        let sampled_bandwidth_hz = slope_hz_per_s * f64::from(samples_per_chirp) / sample_rate_hz;
        let complex_max_range_m = sample_rate_hz * c / (2.0 * slope_hz_per_s);
        let max_range_m = if self.adc().output_fmt.is_complex() {
            complex_max_range_m
        } else {
            complex_max_range_m / 2.0
        };

        let used_tx = self
            .tx_order()
            .iter()
            .fold(0_u32, |mask, &tx| mask | 1 << tx);
        let tx_channels = used_tx.count_ones();
        let rx_channels = self.channels().rx_count();
        let virtual_antennas = tx_channels * rx_channels;
        let angular_resolution_rad = ANGULAR_RESOLUTION_RAD_TIMES_N / f64::from(virtual_antennas);

        let loops = frame.num_loops;
        let chirps_per_frame = (frame.chirp_end_idx - frame.chirp_start_idx + 1) * loops;
        let tx_repeat_s = f64::from(tx_channels) * chirp_period_s;

        DerivedParams {
            start_frequency_hz,
            sweep_end_frequency_hz: start_frequency_hz + slope_hz_per_s * ramp_end_time_s,
            slope_hz_per_s,
            sample_rate_hz,
            wavelength_m,
            sampled_bandwidth_hz,
            range_resolution_m: c / (2.0 * sampled_bandwidth_hz),
            max_range_m,
            adc_start_time_s: profile.adc_start_time_us * 1e-6,
            ramp_end_time_s,
            idle_time_s,
            chirp_period_s,
            velocity_resolution_paper_mps: c
                / (2.0 * start_frequency_hz * chirp_period_s * f64::from(loops)),
            velocity_resolution_tdm_mps: wavelength_m / (2.0 * tx_repeat_s * f64::from(loops)),
            max_velocity_tdm_mps: wavelength_m / (4.0 * tx_repeat_s),
            tx_channels,
            rx_channels,
            virtual_antennas,
            angular_resolution_rad,
            angular_resolution_deg: angular_resolution_rad.to_degrees(),
            samples_per_chirp,
            loops,
            chirps_per_frame,
            frame_period_s: frame.frame_periodicity_ms * 1e-3,
            raw_frame_bytes: u64::from(samples_per_chirp)
                * u64::from(rx_channels)
                * u64::from(self.adc().output_fmt.bytes_per_sample())
                * u64::from(chirps_per_frame),
        }
    }
}
