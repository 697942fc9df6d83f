//! The detection back end shared by both paths: stationary slice →
//! accumulated range profile → range CFAR → angle FFT at the detected bins →
//! angle peaks → target list.

use num_complex::Complex;
use rustfft::FftPlanner;

use crate::angle::{find_peaks, AngleFft};
use crate::cfar::{Cfar, CfarConfigError};
use crate::config::DspConfig;
use crate::interp::{quadratic_peak, to_db};
use crate::targets::{RadarTarget, TargetList};
use crate::tdm::TdmPhaseStep;

/// Range bins in metres and the bins searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RangeAxis {
    /// Metres per range bin, f_s·c / (2·S·N_fft).
    pub(crate) bin_m: f64,
    /// Subtracted from every range (compRangeBiasAndRxChanPhase), m.
    pub(crate) bias_m: f64,
    /// First and last range bin searched (both have neighbours).
    pub(crate) first_bin: usize,
    pub(crate) last_bin: usize,
}

impl RangeAxis {
    pub(crate) fn range_m(&self, bin: f64) -> f64 {
        bin * self.bin_m - self.bias_m
    }
}

/// Everything the detection stages need, allocated at creation.
#[derive(Debug)]
pub(crate) struct Detector {
    pub(crate) axis: RangeAxis,
    /// 10^(angle_threshold_db / 10).
    angle_threshold_ratio: f32,
    /// 10^(−angle_dynamic_range_db / 10).
    angle_dynamic_range_ratio: f32,
    /// 10^(range_sidelobe_db / 10).
    range_sidelobe_ratio: f32,
    /// Cells on each side searched for a stronger neighbour.
    range_sidelobe_reach: usize,
    channels: usize,
    pub(crate) cfar: Cfar,
    pub(crate) angle_fft: AngleFft,
    /// Σ over channels of |slice|², per range bin.
    pub(crate) profile: Box<[f32]>,
    angle_spectrum: Box<[Complex<f32>]>,
    angle_power: Box<[f32]>,
    pub(crate) targets: TargetList,
    pub(crate) range_detections: usize,
}

impl Detector {
    /// A detector for slices of `channels` × `range_bins` (allocates;
    /// start-up). The configuration's sizes have been checked by the caller.
    pub(crate) fn new(
        planner: &mut FftPlanner<f32>,
        axis: RangeAxis,
        channels: usize,
        range_bins: usize,
        config: &DspConfig,
    ) -> Result<Self, CfarConfigError> {
        let angle_fft_size = config.angle_fft_size;
        Ok(Self {
            axis,
            angle_threshold_ratio: 10f32.powf(config.angle_threshold_db / 10.0),
            angle_dynamic_range_ratio: 10f32.powf(-config.angle_dynamic_range_db / 10.0),
            range_sidelobe_ratio: 10f32.powf(config.range_sidelobe_db / 10.0),
            range_sidelobe_reach: config.range_cfar.guard_cells + config.range_cfar.training_cells,
            channels,
            cfar: Cfar::new(config.range_cfar, range_bins)?,
            angle_fft: AngleFft::new(planner, angle_fft_size, channels),
            profile: vec![0.0; range_bins].into_boxed_slice(),
            angle_spectrum: vec![Complex::new(0.0, 0.0); angle_fft_size].into_boxed_slice(),
            angle_power: vec![0.0; angle_fft_size].into_boxed_slice(),
            targets: TargetList::with_capacity(config.max_targets),
            range_detections: 0,
        })
    }

    /// Runs the detection on `slice`, `[array position][range bin]`; with
    /// `tdm` (the correction and the early half's slice, laid out like
    /// `slice`) each detected bin's TX slots are rotated back by the phase
    /// step its own scatterers' motion puts between them.
    pub(crate) fn run(
        &mut self,
        slice: &[Complex<f32>],
        tdm: Option<(&TdmPhaseStep, &[Complex<f32>])>,
    ) {
        let bins = self.profile.len();
        debug_assert_eq!(slice.len(), self.channels * bins);
        self.profile.fill(0.0);
        for channel in slice.chunks_exact(bins) {
            for (power, value) in self.profile.iter_mut().zip(channel) {
                *power += value.norm_sqr();
            }
        }
        self.cfar.prepare(&self.profile);
        self.targets.clear();
        self.range_detections = 0;
        let profile = &self.profile;
        for bin in self.axis.first_bin..=self.axis.last_bin {
            let centre = profile[bin];
            if !(centre > profile[bin - 1] && centre >= profile[bin + 1]) {
                continue;
            }
            let Some(noise) = self.cfar.detect(profile, bin) else {
                continue;
            };
            let reach = bin.saturating_sub(self.range_sidelobe_reach)
                ..(bin + self.range_sidelobe_reach + 1).min(bins);
            let strongest_near = profile[reach].iter().copied().fold(0.0, f32::max);
            if strongest_near > self.range_sidelobe_ratio * centre {
                continue;
            }
            self.range_detections += 1;
            let peak = quadratic_peak(
                to_db(profile[bin - 1]),
                to_db(centre),
                to_db(profile[bin + 1]),
            );
            let range_m = self.axis.range_m(bin as f64 + f64::from(peak.offset_bins)) as f32;
            let at = |channel: usize| channel * bins + bin;
            let rotations = tdm.map(|(step, early)| {
                (
                    step,
                    step.slot_rotations(|p| early[at(p)], |p| slice[at(p)]),
                )
            });
            self.angle_fft.transform_into(
                &mut self.angle_spectrum,
                |_, channel| match &rotations {
                    Some((step, rotations)) => slice[at(channel)] * rotations[step.slot(channel)],
                    None => slice[at(channel)],
                },
            );
            for (power, value) in self.angle_power.iter_mut().zip(&*self.angle_spectrum) {
                *power = value.norm_sqr();
            }
            let noise_db = to_db(noise);
            let (angle_fft, targets) = (&self.angle_fft, &mut self.targets);
            find_peaks(
                &self.angle_power,
                noise * self.angle_threshold_ratio,
                self.angle_dynamic_range_ratio,
                |angle_peak| {
                    targets.push(RadarTarget {
                        range_m,
                        angle_rad: angle_fft.angle_rad(angle_peak.bin),
                        power_db: angle_peak.power_db,
                        snr_db: angle_peak.power_db - noise_db,
                    })
                },
            );
        }
    }
}
