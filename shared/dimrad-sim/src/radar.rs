//! Raw ADC synthesis: every chirp of every TX at its true transmit time,
//! every RX, every sample (conventions §2), into a DCA1000 [`RawCube`].
//!
//! For chirp c of a frame starting at t_f, the transmit time is
//! t_c = t_f + (loop · N_tx + slot) · T_ch with T_ch = idle + rampEnd. For
//! each echo at range R (from the radar's pose at the first ADC sample,
//! t_c + adcStart) and with R' at the last sample, sample n is
//!
//! A · exp(j (4π/c) [R·f_a + n (S R / f_s + (R' − R) f_a / (N − 1))] + j π m sin θ)
//!
//! where f_a = f₀ + S · adcStart is the carrier at the first sample, S the
//! slope, f_s the sample rate and m = 4 · TX + RX the element of the λ/2
//! virtual array (along the sensor's +z, so +θ is up). This is
//! 2π f_b n / f_s + φ with f_b = 2 S R / c and φ = 4π R / λ: the carrier
//! phase changes by 4π v ΔT / λ between chirps (Doppler, from the radar's
//! and the target's motion) and the intra-chirp Doppler shifts f_b by 2v/λ.
//! The only term dropped is (4π/c) S (R' − R) n² / (f_s (N − 1)), below
//! 0.02 rad at 3 m/s.
//!
//! Propagation uses the physical speed of light
//! ([`PHYSICAL_SPEED_OF_LIGHT_M_PER_S`]); the processing side uses the SDK's
//! 3e8, so ranges come out 0.07 % long, as on a real device.
//!
//! The amplitude is A = A_ref · √σ · (R_ref / R)² · cos^q(off-boresight
//! angle) (power ∝ σ / R⁴) with A_ref set by the SNR at the reference range.
//! Each echo's phasor is computed once per (chirp, echo) and advanced by a
//! per-sample rotation; the RX phases and channel errors are constant
//! multipliers. Thermal noise is complex Gaussian; the sum is rounded to
//! int16 and clipped, and clipped values are counted.

use std::f64::consts::PI;

use dimrad_core::dca1000::{RawCube, RawFrameLayout};
use dimrad_core::radar_config::{RadarConfig, RawLayoutError, PHYSICAL_SPEED_OF_LIGHT_M_PER_S};
use num_complex::Complex;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::gait::Trajectory;
use crate::params::RadarSimParams;

/// One echo source for a frame: a point, its motion and its complex strength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// World (x forward, y up, lateral) at the frame start, m.
    pub position_m: [f64; 3],
    /// World velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// √σ times the reflection phase and the frame's fluctuation, √m².
    pub amplitude: Complex<f64>,
}

/// What the synthesis of one frame noticed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameStats {
    /// I or Q values that exceeded the int16 range and were clipped.
    pub clipped_values: u64,
}

/// Why [`AdcSynthesizer::new`] failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SynthesizerError {
    /// The configuration has no raw ADC layout (real output, odd samples, ...).
    #[error("the radar configuration cannot be captured raw: {0}")]
    Layout(#[from] RawLayoutError),
    /// The reference range or noise level is not finite and positive.
    #[error("reference range and noise level must be positive")]
    NotPositive,
}

#[derive(Debug, Clone, Copy)]
struct ChirpTiming {
    /// Start of the chirp after the frame start, s.
    offset_s: f64,
    /// Index into the channel tables: slot in the loop.
    slot: usize,
}

/// Turns echoes into raw ADC frames for one radar configuration; all
/// buffers are allocated at creation.
#[derive(Debug, Clone)]
pub struct AdcSynthesizer {
    layout: RawFrameLayout,
    chirps: Vec<ChirpTiming>,
    /// Virtual-array element m = 4 · TX + RX of (slot, rx), in λ/2 units.
    element: Vec<f64>,
    /// Channel error (TX phase × RX gain and phase) of (slot, rx).
    channel_gain: Vec<Complex<f64>>,
    first_sample_hz: f64,
    slope_hz_per_s: f64,
    sample_rate_hz: f64,
    adc_start_s: f64,
    sampling_s: f64,
    max_beat_hz: f64,
    amplitude_ref_counts: f64,
    reference_range_m: f64,
    noise_sd_counts: Option<f64>,
    pattern_exponent: f64,
    min_range_m: f64,
    /// The frame's sum before noise and quantisation, `[chirp][rx][sample]`.
    sum: Vec<Complex<f64>>,
    /// One echo's samples of one chirp.
    phasors: Vec<Complex<f64>>,
}

impl AdcSynthesizer {
    /// A synthesizer for `config` with the front end of `params`.
    pub fn new(config: &RadarConfig, params: &RadarSimParams) -> Result<Self, SynthesizerError> {
        if !(params.reference_range_m > 0.0 && params.noise_rms_counts > 0.0) {
            return Err(SynthesizerError::NotPositive);
        }
        let layout = config.raw_frame_layout()?;
        let derived = config.derived();
        let tx_order = config.tx_order();
        let rx_mask = config.channels().rx_enable_mask;
        let rx_physical: Vec<usize> = (0..4).filter(|rx| rx_mask & (1 << rx) != 0).collect();

        let chirps = (0..layout.chirps_per_frame())
            .map(|chirp| ChirpTiming {
                offset_s: chirp as f64 * derived.chirp_period_s,
                slot: chirp % tx_order.len(),
            })
            .collect();
        let mut element = Vec::new();
        let mut channel_gain = Vec::new();
        for &tx in tx_order {
            for &rx in &rx_physical {
                element.push((4 * tx + rx) as f64);
                let gain = 10f64.powf(params.rx_gain_db[rx] / 20.0);
                let phase_rad = (params.rx_phase_deg[rx] + params.tx_phase_deg[tx]).to_radians();
                channel_gain.push(Complex::from_polar(gain, phase_rad));
            }
        }
        let samples = layout.samples_per_chirp();
        Ok(Self {
            layout,
            chirps,
            element,
            channel_gain,
            first_sample_hz: derived.start_frequency_hz
                + derived.slope_hz_per_s * derived.adc_start_time_s,
            slope_hz_per_s: derived.slope_hz_per_s,
            sample_rate_hz: derived.sample_rate_hz,
            adc_start_s: derived.adc_start_time_s,
            sampling_s: (samples - 1) as f64 / derived.sample_rate_hz,
            max_beat_hz: derived.sample_rate_hz,
            amplitude_ref_counts: params.noise_rms_counts * 10f64.powf(params.snr_db / 20.0),
            reference_range_m: params.reference_range_m,
            noise_sd_counts: params
                .thermal_noise
                .then_some(params.noise_rms_counts / 2f64.sqrt()),
            pattern_exponent: params.pattern_exponent,
            min_range_m: params.min_range_m,
            sum: vec![Complex::new(0.0, 0.0); layout.complex_samples_per_frame()],
            phasors: vec![Complex::new(0.0, 0.0); samples],
        })
    }

    /// The frame layout the synthesizer fills.
    pub fn layout(&self) -> RawFrameLayout {
        self.layout
    }

    /// Signal amplitude of a 1 m² scatterer on the boresight at the
    /// reference range, ADC counts.
    pub fn reference_amplitude_counts(&self) -> f64 {
        self.amplitude_ref_counts
    }

    /// Synthesizes the frame that starts at `frame_start_s` with the radar
    /// moving along `trajectory`, into `cube`; `rng` draws the noise.
    ///
    /// # Panics
    /// If `cube` has another layout than [`AdcSynthesizer::layout`].
    pub fn synthesize(
        &mut self,
        frame_start_s: f64,
        trajectory: &dyn Trajectory,
        echoes: &[Echo],
        rng: &mut impl Rng,
        cube: &mut RawCube,
    ) -> FrameStats {
        assert_eq!(cube.layout(), self.layout, "cube of another layout");
        self.synthesize_into(frame_start_s, trajectory, echoes, rng, cube.as_mut_slice())
    }

    /// [`AdcSynthesizer::synthesize`] into any storage of the [`RawCube`]
    /// layout (`[chirp][rx][sample]`, e.g. a shared-memory payload), so a
    /// frame is written once, where it is consumed. Allocates nothing.
    ///
    /// # Panics
    /// If `samples` does not hold exactly one frame of
    /// [`AdcSynthesizer::layout`].
    pub fn synthesize_into(
        &mut self,
        frame_start_s: f64,
        trajectory: &dyn Trajectory,
        echoes: &[Echo],
        rng: &mut impl Rng,
        samples_out: &mut [Complex<i16>],
    ) -> FrameStats {
        assert_eq!(
            samples_out.len(),
            self.layout.complex_samples_per_frame(),
            "storage of another layout"
        );
        let rx_count = self.layout.rx_channels();
        let samples = self.layout.samples_per_chirp();
        let c = PHYSICAL_SPEED_OF_LIGHT_M_PER_S;
        let beat_hz_per_m = 2.0 * self.slope_hz_per_s / c;
        self.sum.fill(Complex::new(0.0, 0.0));

        for (chirp_index, chirp) in self.chirps.iter().enumerate() {
            let first_s = chirp.offset_s + self.adc_start_s;
            let last_s = first_s + self.sampling_s;
            let pose_first = trajectory.pose(frame_start_s + first_s);
            let pose_last = trajectory.pose(frame_start_s + last_s);
            let (sin_g, cos_g) = pose_first.gamma_rad.sin_cos();
            let chirp_sum = &mut self.sum
                [chirp_index * rx_count * samples..(chirp_index + 1) * rx_count * samples];
            let channels = chirp.slot * rx_count..(chirp.slot + 1) * rx_count;

            for echo in echoes {
                let at = |t_s: f64| -> [f64; 3] {
                    [0, 1, 2].map(|axis| echo.position_m[axis] + echo.velocity_mps[axis] * t_s)
                };
                let target_first = at(first_s);
                let target_last = at(last_s);
                let offset = [
                    target_first[0] - pose_first.position_m[0],
                    target_first[1] - pose_first.position_m[1],
                    target_first[2],
                ];
                let range_m = norm(offset);
                if range_m < self.min_range_m || beat_hz_per_m * range_m >= self.max_beat_hz {
                    continue;
                }
                let range_last_m = norm([
                    target_last[0] - pose_last.position_m[0],
                    target_last[1] - pose_last.position_m[1],
                    target_last[2],
                ]);
                let cos_off = (offset[0] * cos_g + offset[1] * sin_g) / range_m;
                if cos_off <= 0.0 {
                    continue;
                }
                let sin_theta = (-offset[0] * sin_g + offset[1] * cos_g) / range_m;
                let gain = cos_off.powf(self.pattern_exponent)
                    * (self.reference_range_m / range_m).powi(2)
                    * self.amplitude_ref_counts;

                let phase_rad = 4.0 * PI / c * range_m * self.first_sample_hz;
                let step_rad = 4.0 * PI / c
                    * (self.slope_hz_per_s * range_m / self.sample_rate_hz
                        + (range_last_m - range_m) * self.first_sample_hz
                            / (samples - 1).max(1) as f64);
                let step = Complex::from_polar(1.0, step_rad);
                let mut phasor = echo.amplitude * Complex::from_polar(gain, phase_rad);
                for value in &mut self.phasors {
                    *value = phasor;
                    phasor *= step;
                }
                for (rx, channel) in channels.clone().enumerate() {
                    let array = Complex::from_polar(1.0, PI * self.element[channel] * sin_theta)
                        * self.channel_gain[channel];
                    let out = &mut chirp_sum[rx * samples..(rx + 1) * samples];
                    for (sum, value) in out.iter_mut().zip(&self.phasors) {
                        *sum += array * value;
                    }
                }
            }
        }

        let mut stats = FrameStats::default();
        for (out, value) in samples_out.iter_mut().zip(&self.sum) {
            let mut noisy = *value;
            if let Some(sd) = self.noise_sd_counts {
                let re: f64 = StandardNormal.sample(rng);
                let im: f64 = StandardNormal.sample(rng);
                noisy += Complex::new(re * sd, im * sd);
            }
            *out = Complex::new(
                quantize(noisy.re, &mut stats),
                quantize(noisy.im, &mut stats),
            );
        }
        stats
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn quantize(value: f64, stats: &mut FrameStats) -> i16 {
    let rounded = value.round();
    if rounded > f64::from(i16::MAX) || rounded < f64::from(i16::MIN) {
        stats.clipped_values += 1;
    }
    rounded.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}
