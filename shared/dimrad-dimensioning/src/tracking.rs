//! One track per staircase over an approach: depth and height are static
//! states estimated robustly from every frame's staircase fit, the distance
//! to the first riser a moving one, re-identified in every frame that
//! measures it and predicted in between.
//!
//! - Depth and height: Huber M-estimates (k = 1.345, scale from the
//!   median absolute deviation) over the track's frames, each frame's
//!   height counted by the precision its fit reports relative to the
//!   others' (the `robust_window` module; depths count alike), with their
//!   sandwich variance s²·Σv²ψ²/(Σ′v²)² times correlation_frames, plus a
//!   systematic floor that no number of frames removes: the inclination's
//!   error δγ tilts the whole flight, so the rise, measured over a going
//!   d, is off by d·δγ and the going, over a rise h, by h·δγ.
//! - Distance: a frame's first riser is re-identified against the
//!   prediction (a whole number of risers off it); each hypothesis of
//!   which riser is the first gains the likelihood of the fit's error
//!   (late four times as often as early), the track follows the likeliest
//!   and reports the distance once that is `confirmed_probability` (0.8)
//!   probable. The prediction is the radar's advance that the IMU
//!   dead-reckons ([`crate::odometry`]), so the votes of one stance carry
//!   across the swing into the next, and a frame without a fit carries the
//!   distance on ("tracked only", σ growing with the advance); without
//!   the IMU's advance the distance is predicted with the approach's mean
//!   progress per frame, its σ growing with the gait's step per frame,
//!   and re-acquired after a gap.
//! - A track is reported once two frames have fitted the staircase; a lone
//!   fit (clutter on a bare floor or a wall, now and then) is forgotten
//!   after 3 frames without another.
//! - A new track starts when `new_track_after_frames` frames in a row
//!   disagree with the track by more than `disagreement_sigmas` of its
//!   spread (another staircase), or after `lost_after_frames` frames
//!   without a measurement (the top of the flight, or a turn away).
//!
//! ```
//! use dimrad_dimensioning::staircase::StaircaseFit;
//! use dimrad_dimensioning::tracking::{StaircaseTracker, TrackingConfig};
//! use dimrad_dimensioning::StairDimensions;
//!
//! let mut tracker = StaircaseTracker::new(TrackingConfig::default());
//! let frame = |depth_cm, height_cm, first_riser_x_m| StaircaseFit {
//!     dimensions: StairDimensions { depth_cm, height_cm },
//!     first_riser_x_m,
//!     risers: 3,
//!     depth_sigma_cm: 0.5,
//!     height_sigma_cm: 1.5,
//!     distance_sigma_m: 0.01,
//! };
//! for (k, height_cm) in [17.0, 18.5, 16.0, 17.5, 25.0, 17.2].into_iter().enumerate() {
//!     tracker.update(Some(&frame(30.0, height_cm, 2.0 - 0.05 * k as f32)), None);
//! }
//! let track = tracker.update(None, None).unwrap();
//! assert!((track.dimensions.height_cm - 17.2).abs() < 0.5, "{track:?}");
//! assert!(!track.measured, "no fit in this frame: tracked only");
//! assert!((track.first_riser_x_m - 1.70).abs() < 0.02, "predicted on: {track:?}");
//! ```

use serde::{Deserialize, Serialize};

use crate::odometry::Odometry;
use crate::robust_window::{ByPrecision, Equal, Robust, RobustWindow};
use crate::staircase::StaircaseFit;
use crate::StairDimensions;

/// Settings of the staircase tracker (`[dimensioning.tracking]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackingConfig {
    /// Most recent frame fits a track keeps (≈ 13 s at 10 Hz).
    pub window: usize,
    /// Frames over which per-frame errors stay correlated: n frames count
    /// as n / this independent ones in the σ.
    pub correlation_frames: f32,
    /// σ of the inclination's error that an approach's frames share,
    /// degrees: it tilts the whole flight, which no averaging removes, and
    /// makes the systematic floor of the tracked σ (a rise measured over a
    /// going d is off by d·δγ, a going over a rise h by h·δγ). The error
    /// that changes over the gait cycle averages out with the frames.
    pub inclination_sigma_deg: f32,
    /// σ of a measured distance beyond the comb fit's own, m.
    pub distance_floor_sigma_m: f32,
    /// How far the walker may move in one frame beyond the prediction (σ
    /// of the distance's prediction per frame without the IMU's advance), m.
    pub step_sigma_m: f32,
    /// σ of the IMU's dead-reckoned advance per metre travelled
    /// ([`crate::odometry`]).
    pub odometry_sigma_per_m: f32,
    /// A frame disagrees with the track when its depth or height is this
    /// many spreads of the track away.
    pub disagreement_sigmas: f32,
    /// Consecutive disagreeing frames that start a new track.
    pub new_track_after_frames: u32,
    /// Frames without a measurement after which the track is dropped.
    pub lost_after_frames: u32,
    /// Probability that the track's riser is the first riser at which its
    /// distance is reported (two frames in a row that agree give 0.92, one
    /// alone 0.69): lower reports the distance in more frames and on the
    /// wrong riser more often.
    pub confirmed_probability: f32,
}

impl Default for TrackingConfig {
    /// 128 frames, 4 frames per independent error, an inclination σ of
    /// 0.5° (the RMS over the validation approaches of each approach's mean
    /// error of the IMU filter after its first second, 0.48°:
    /// docs/dimensioning.md), a distance floor of 0.7 cm (68 % of the
    /// reported distances on the right riser lie within it on the
    /// validation seeds 1–3: their errors are heavier-tailed than a
    /// Gaussian, whose RMS, 1.2 cm, holds 80 %), and the distance reported once its
    /// riser is 0.8 probable (a single frame's fit is not enough).
    fn default() -> Self {
        Self {
            window: 128,
            correlation_frames: 4.0,
            inclination_sigma_deg: 0.5,
            distance_floor_sigma_m: 0.007,
            step_sigma_m: 0.15,
            odometry_sigma_per_m: 0.03,
            disagreement_sigmas: 5.0,
            new_track_after_frames: 5,
            lost_after_frames: 30,
            confirmed_probability: 0.8,
        }
    }
}

/// The tracked staircase after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedStaircase {
    /// Depth and height, cm.
    pub dimensions: StairDimensions,
    /// σ of the depth, cm.
    pub depth_sigma_cm: f32,
    /// σ of the height, cm.
    pub height_sigma_cm: f32,
    /// Horizontal distance to the first riser, m.
    pub first_riser_x_m: f32,
    /// σ of that distance, m.
    pub distance_sigma_m: f32,
    /// Whether the frames agree on which riser is the first (at least two
    /// in a row), and this frame measured the distance or the IMU's
    /// advance carried it from the last measurement.
    pub distance_confirmed: bool,
    /// Whether this frame measured the staircase (else: tracked only,
    /// the distance predicted).
    pub measured: bool,
    /// Frames that entered the track.
    pub frames: u32,
}

impl TrackedStaircase {
    /// The distance to the first riser and its σ, m, as reported: only when
    /// confirmed (a prediction by the mean progress per frame is not
    /// precise enough to act on).
    pub fn reported_distance(&self) -> Option<(f32, f32)> {
        self.distance_confirmed
            .then_some((self.first_riser_x_m, self.distance_sigma_m))
    }
}

/// The distance to the first riser, moving.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct DistanceState {
    x_m: f32,
    sigma_m: f32,
    progress_m_per_frame: f32,
    frames_since_measured: u32,
    /// The radar's advance when `x_m` was measured.
    odometry: Option<Odometry>,
    /// Decaying log-likelihood of each hypothesis "the first riser lies j
    /// risers from the track's", index j + `OFFSET_ZERO`.
    log_likelihood: [f32; OFFSETS],
}

impl DistanceState {
    /// The distance and its σ, m, `frames` frames after the last
    /// measurement at a frame whose advance is `now`: carried by the IMU's
    /// advance when it is known then and now (in one epoch), else the mean
    /// progress per frame's guess.
    fn prediction(
        &self,
        now: Option<Odometry>,
        frames: u32,
        config: &TrackingConfig,
    ) -> Prediction {
        match now
            .zip(self.odometry)
            .and_then(|(now, then)| now.advance_since(&then))
        {
            Some(travelled_m) => Prediction {
                x_m: self.x_m - travelled_m,
                sigma_m: self
                    .sigma_m
                    .hypot(config.odometry_sigma_per_m * travelled_m),
                carried: true,
            },
            None => Prediction {
                x_m: self.x_m + self.progress_m_per_frame * frames as f32,
                sigma_m: self.sigma_m.hypot(config.step_sigma_m * frames as f32),
                carried: false,
            },
        }
    }

    /// Probability that the track's own riser is the first riser.
    fn probability_of_own_riser(&self) -> f32 {
        let best = self
            .log_likelihood
            .iter()
            .copied()
            .fold(f32::NEG_INFINITY, f32::max);
        let total: f32 = self.log_likelihood.iter().map(|l| (l - best).exp()).sum();
        (self.log_likelihood[OFFSET_ZERO] - best).exp() / total
    }
}

/// Where the track expects the first riser.
#[derive(Debug, Clone, Copy)]
struct Prediction {
    x_m: f32,
    sigma_m: f32,
    /// Whether the IMU's advance carried it from the last measurement.
    carried: bool,
}

/// The log-likelihoods after one frame whose first riser is `error`
/// risers from the truth, for each hypothesis j: ln P(error = offset − j).
fn first_riser_log_likelihood(offset: i32) -> [f32; OFFSETS] {
    let mut log_likelihood = [0.0; OFFSETS];
    for (slot, value) in log_likelihood.iter_mut().enumerate() {
        let error = offset - (slot as i32 - OFFSET_ZERO as i32);
        let rate = usize::try_from(error + OFFSET_ZERO as i32)
            .ok()
            .and_then(|index| FIRST_RISER_ERROR_RATES.get(index))
            .copied()
            .unwrap_or(FIRST_RISER_ERROR_RATE_BEYOND);
        *value = rate.ln();
    }
    log_likelihood
}

/// Frames without a measurement after which the first riser is
/// re-acquired from the next frame alone.
const REACQUIRE_AFTER_FRAMES: u32 = 2;

/// Offsets −2 … 2 risers are weighed.
const OFFSETS: usize = 5;
/// The slot of offset 0.
const OFFSET_ZERO: usize = 2;
/// How often a frame's fit takes the first riser 2, 1 risers early, right,
/// 1, 2 risers late (validation split: right 68.8 %, late 20.5 %, early
/// 5.3 %). Late is four times as likely as early: the nearest risers leave
/// the zero-Doppler slice first and the first riser's peak sinks to the
/// floor line, while floor clutter must fall on the comb to be taken for
/// a riser.
const FIRST_RISER_ERROR_RATES: [f32; OFFSETS] = [0.013, 0.053, 0.69, 0.205, 0.026];
/// The rate of any larger error.
const FIRST_RISER_ERROR_RATE_BEYOND: f32 = 0.003;
/// Log-likelihoods keep this share per measured frame: the frames of one
/// stance phase err alike, so they are not independent evidence.
const LOG_LIKELIHOOD_DECAY: f32 = 0.8;

/// The tracker; allocation-free after construction. Its whole state
/// serialises, so that a replay can start where a running worker was.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StaircaseTracker {
    config: TrackingConfig,
    /// The frames' depths, all alike. The comb's σ of its spacing does not
    /// tell the frames' depth errors apart: weighting by it read the fused
    /// depth worse under four of the nine physics of
    /// `scripts/physics-sweep` (0.24–0.31 cm against 0.15–0.22) and no
    /// better under the others.
    depth: RobustWindow<Equal>,
    /// The frames' heights, each by its fit's precision.
    height: RobustWindow<ByPrecision>,
    distance: Option<DistanceState>,
    disagreeing_in_a_row: u32,
    frames: u32,
    /// The depth and height estimates after the last frame that changed
    /// them.
    last: Option<(Robust, Robust)>,
}

/// Fits a track needs before it is reported.
const CONFIRMING_FITS: u32 = 2;
/// How far a second fit's depth may lie from the first for the two to be
/// one staircase, cm (three times the per-frame depth error on the
/// validation split, 0.96 cm MAE).
const CONFIRMING_DEPTH_CM: f32 = 3.0;
/// Frames without a fit after which a track of a single fit is forgotten.
const TENTATIVE_FRAMES: u32 = 3;

/// Spreads below these are not believed (per-frame noise is never that
/// small): depth, height cm.
const MIN_SPREAD_CM: f32 = 0.3;

/// The σ a fit's height counts with lies within these, cm: a guard
/// against a degenerate fit's covariance, so that no single frame's weight
/// runs away (the smallest σ of the reported per-frame fits on the
/// validation split is 0.15 cm), and a fit that gives no finite σ counts
/// as little as the largest.
const FIT_SIGMA_RANGE_CM: (f32, f32) = (0.1, 100.0);

/// The σ `fit`'s height counts with in the window: its own, within
/// [`FIT_SIGMA_RANGE_CM`].
fn height_weight_sigma_cm(fit: &StaircaseFit) -> f32 {
    let (least, most) = FIT_SIGMA_RANGE_CM;
    if fit.height_sigma_cm.is_finite() {
        fit.height_sigma_cm.clamp(least, most)
    } else {
        most
    }
}

/// Whether `fit` can be a measurement: its dimensions are finite (one
/// that is not would poison the windows).
fn is_measurement(fit: &StaircaseFit) -> bool {
    fit.dimensions.depth_cm.is_finite() && fit.dimensions.height_cm.is_finite()
}

impl StaircaseTracker {
    /// A tracker with room for `config.window` frames (at least 1).
    pub fn new(config: TrackingConfig) -> Self {
        let window = config.window.max(1);
        Self {
            config: TrackingConfig { window, ..config },
            depth: RobustWindow::new(window),
            height: RobustWindow::new(window),
            distance: None,
            disagreeing_in_a_row: 0,
            frames: 0,
            last: None,
        }
    }

    /// Takes over `saved`, the state of a tracker with the same settings
    /// (serialised by a running worker; its windows, read back, have room
    /// for the whole window, so later frames allocate nothing); false, and
    /// nothing changes, when its settings, or the window its windows were
    /// sized for, differ from this tracker's.
    pub fn continue_from(&mut self, saved: Self) -> bool {
        let window = self.config.window;
        if saved.config != self.config
            || saved.depth.capacity() != window
            || saved.height.capacity() != window
        {
            return false;
        }
        *self = saved;
        true
    }

    /// Forgets the track (a new approach).
    pub fn clear(&mut self) {
        self.depth.clear();
        self.height.clear();
        self.distance = None;
        self.disagreeing_in_a_row = 0;
        self.frames = 0;
        self.last = None;
    }

    /// Takes one frame's fit (`None`: the frame showed no staircase) and
    /// the radar's advance at the frame (`None`: unknown), and returns the
    /// track, `None` while there is none.
    pub fn update(
        &mut self,
        fit: Option<&StaircaseFit>,
        odometry: Option<Odometry>,
    ) -> Option<TrackedStaircase> {
        self.update_following(fit, odometry, |_| None)
    }

    /// As [`Self::update`], but once the frame has measured the track's
    /// riser and that riser is confirmed, the depth and height the track
    /// adds are those of `refit(first_riser_x_m)`: the frame's targets
    /// fitted with the track's first riser (when it gives a fit). The
    /// frame's own fit still votes for the riser, so that the votes stay
    /// independent of the track; its dimensions would add the fits on a
    /// wrong riser (a late one reads high, an early one low) to the
    /// estimates.
    pub fn update_following(
        &mut self,
        fit: Option<&StaircaseFit>,
        odometry: Option<Odometry>,
        refit: impl FnOnce(f32) -> Option<StaircaseFit>,
    ) -> Option<TrackedStaircase> {
        let mut measured = false;
        let fit = fit.filter(|fit| is_measurement(fit));
        if let Some(fit) = fit {
            if self.frames == 1 && !self.confirms(fit) {
                // A second fit of another depth is not the same staircase:
                // the lone fit is forgotten and this one is the new one.
                self.clear();
            }
            let mut disagrees = self.disagrees(fit);
            if disagrees {
                self.disagreeing_in_a_row += 1;
                if self.disagreeing_in_a_row >= self.config.new_track_after_frames {
                    self.clear();
                    disagrees = false;
                }
            }
            if !disagrees {
                self.disagreeing_in_a_row = 0;
                self.measure_distance(fit, odometry);
                let confirmed = self.distance.filter(|state| {
                    state.probability_of_own_riser() >= self.config.confirmed_probability
                });
                let measurement = confirmed
                    .and_then(|state| refit(state.x_m))
                    .filter(is_measurement)
                    .unwrap_or(*fit);
                self.depth.push(measurement.dimensions.depth_cm);
                self.height.push(
                    measurement.dimensions.height_cm,
                    height_weight_sigma_cm(&measurement),
                );
                self.frames += 1;
                measured = true;
            }
        }
        if !measured {
            self.predict_distance();
        }
        if self.frames < CONFIRMING_FITS {
            // One fit is not yet a staircase: clutter on a bare floor or a
            // wall gives one now and then, a staircase another within a few
            // frames. A lone fit is forgotten.
            if self
                .distance
                .is_some_and(|state| state.frames_since_measured >= TENTATIVE_FRAMES)
            {
                self.clear();
            }
            return None;
        }
        let state = self.distance?;
        let Prediction {
            x_m: first_riser_x_m,
            sigma_m: distance_sigma_m,
            carried,
        } = state.prediction(odometry, state.frames_since_measured, &self.config);
        let correlation = self.config.correlation_frames;
        if measured || self.last.is_none() {
            self.last = self
                .depth
                .estimate(MIN_SPREAD_CM, correlation)
                .zip(self.height.estimate(MIN_SPREAD_CM, correlation));
        }
        let (depth, height) = self.last?;
        let tilt_rad = self.config.inclination_sigma_deg.to_radians();
        Some(TrackedStaircase {
            dimensions: StairDimensions {
                depth_cm: depth.value,
                height_cm: height.value,
            },
            depth_sigma_cm: depth.sigma.hypot(height.value * tilt_rad),
            height_sigma_cm: height.sigma.hypot(depth.value * tilt_rad),
            first_riser_x_m,
            distance_sigma_m,
            distance_confirmed: (measured || carried)
                && self.distance.is_some_and(|d| {
                    d.probability_of_own_riser() >= self.config.confirmed_probability
                }),
            measured,
            frames: self.frames,
        })
    }

    /// Whether `fit` confirms the track's lone first fit: the same depth,
    /// the most precise dimension of a fit (its comb spacing, within about
    /// a centimetre per frame), within `CONFIRMING_DEPTH_CM`. Floor
    /// clutter and a wall that line up once rarely line up again at the
    /// same spacing.
    fn confirms(&self, fit: &StaircaseFit) -> bool {
        let first_depth_cm = self.depth.newest().unwrap_or(f32::NAN);
        (fit.dimensions.depth_cm - first_depth_cm).abs() <= CONFIRMING_DEPTH_CM
    }

    /// Whether `fit` lies too far from an established track (as the last
    /// frame left it).
    fn disagrees(&self, fit: &StaircaseFit) -> bool {
        if self.depth.len() < 3 {
            return false;
        }
        let limit = self.config.disagreement_sigmas;
        let off = |state: Option<Robust>, value: f32| {
            state.is_some_and(|r| (value - r.value).abs() > limit * r.spread.max(1.0))
        };
        let (depth, height) = self.last.unzip();
        off(depth, fit.dimensions.depth_cm) || off(height, fit.dimensions.height_cm)
    }

    /// Re-identifies the frame's first riser against the prediction: it
    /// lies a whole number of risers (its offset) from the track's. Each
    /// hypothesis "the first riser is j risers from the track's" gains the
    /// log-likelihood that the fit erred by offset − j (its measured error
    /// rates; earlier frames' evidence decays by `LOG_LIKELIHOOD_DECAY`),
    /// and the track moves to the likeliest. One frame that took a later
    /// riser for the first does not move a track that earlier frames
    /// confirmed; a track that started on the wrong riser is corrected by
    /// the frames that follow. Returns nothing: every fit measures.
    fn measure_distance(&mut self, fit: &StaircaseFit, odometry: Option<Odometry>) {
        let config = self.config;
        let sigma_m = fit.distance_sigma_m.hypot(config.distance_floor_sigma_m);
        let fresh = DistanceState {
            x_m: fit.first_riser_x_m,
            sigma_m,
            progress_m_per_frame: 0.0,
            frames_since_measured: 0,
            odometry,
            log_likelihood: first_riser_log_likelihood(0),
        };
        let Some(state) = self.distance.as_mut() else {
            self.distance = Some(fresh);
            return;
        };
        let frames = state.frames_since_measured + 1;
        let prediction = state.prediction(odometry, frames, &config);
        if !prediction.carried && state.frames_since_measured >= REACQUIRE_AFTER_FRAMES {
            // After a gap (a swing) without the IMU's advance the prediction
            // is too coarse to tell risers apart: the frame's own first
            // riser starts afresh and later frames confirm or correct it.
            *state = DistanceState {
                progress_m_per_frame: state.progress_m_per_frame,
                ..fresh
            };
            return;
        }
        let predicted_m = prediction.x_m;
        let depth_m = fit.dimensions.depth_cm / 100.0;
        let offset = ((fit.first_riser_x_m - predicted_m) / depth_m).round() as i32;
        let evidence = first_riser_log_likelihood(offset);
        for (log_likelihood, frame) in state.log_likelihood.iter_mut().zip(evidence) {
            *log_likelihood = *log_likelihood * LOG_LIKELIHOOD_DECAY + frame;
        }
        let likeliest = (0..OFFSETS)
            .max_by(|&a, &b| state.log_likelihood[a].total_cmp(&state.log_likelihood[b]))
            .unwrap_or(OFFSET_ZERO);
        let track_offset = likeliest as i32 - OFFSET_ZERO as i32;
        if track_offset != 0 {
            // The track moves to the likeliest riser; hypotheses beyond the
            // weighed ones come in as unlikely as an unexpected error.
            let least = state
                .log_likelihood
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min);
            let mut shifted = [least + FIRST_RISER_ERROR_RATE_BEYOND.ln(); OFFSETS];
            for (slot, log_likelihood) in state.log_likelihood.iter().enumerate() {
                let moved = slot as i32 - track_offset;
                if (0..OFFSETS as i32).contains(&moved) {
                    shifted[moved as usize] = *log_likelihood;
                }
            }
            state.log_likelihood = shifted;
        }
        let measured_m = fit.first_riser_x_m - (offset - track_offset) as f32 * depth_m;
        if state.frames_since_measured == 0 || track_offset == 0 {
            // The last measurement, moved to the track's riser.
            let last_m = state.x_m + track_offset as f32 * depth_m;
            let progress = (measured_m - last_m) / frames as f32;
            state.progress_m_per_frame = 0.7 * state.progress_m_per_frame + 0.3 * progress;
        }
        state.x_m = measured_m;
        state.sigma_m = sigma_m;
        state.frames_since_measured = 0;
        state.odometry = odometry;
    }

    /// Carries the distance one frame on without a measurement.
    fn predict_distance(&mut self) {
        let Some(state) = self.distance.as_mut() else {
            return;
        };
        state.frames_since_measured += 1;
        if state.frames_since_measured > self.config.lost_after_frames {
            self.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn fit_at(first_riser_x_m: f32) -> StaircaseFit {
        StaircaseFit {
            dimensions: StairDimensions {
                depth_cm: 29.0,
                height_cm: 17.0,
            },
            first_riser_x_m,
            risers: 3,
            depth_sigma_cm: 0.5,
            height_sigma_cm: 1.5,
            distance_sigma_m: 0.01,
        }
    }

    /// The IMU's advance, m, in epoch 0.
    fn advanced(advance_m: f64) -> Option<Odometry> {
        Some(Odometry {
            advance_m,
            velocity_mps: 0.0,
            epoch: 0,
        })
    }

    #[test]
    fn a_frame_s_height_counts_by_its_fit_s_precision_and_every_depth_alike() {
        // Ten fits read 17 cm with σ 0.5 and ten read 19 cm with σ 2, at
        // the same riser; their depths disagree the other way round.
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        let mut track = None;
        for frame in 0..20 {
            let precise = frame % 2 == 0;
            let fit = StaircaseFit {
                dimensions: StairDimensions {
                    depth_cm: if precise { 29.0 } else { 30.0 },
                    height_cm: if precise { 17.0 } else { 19.0 },
                },
                depth_sigma_cm: if precise { 2.0 } else { 0.5 },
                height_sigma_cm: if precise { 0.5 } else { 2.0 },
                ..fit_at(2.0)
            };
            track = tracker.update(Some(&fit), advanced(0.0));
        }
        let track = track.expect("a track");
        assert!(track.dimensions.height_cm < 17.5, "{track:?}");
        // The depth: the plain Huber estimate of 29 and 30 cm, midway.
        assert!((track.dimensions.depth_cm - 29.5).abs() < 0.05, "{track:?}");
        // A fit without a finite σ still measures, and counts as little as
        // the least precise.
        let unsure = StaircaseFit {
            dimensions: StairDimensions {
                depth_cm: 29.5,
                height_cm: 21.0,
            },
            height_sigma_cm: f32::NAN,
            ..fit_at(2.0)
        };
        let after = tracker
            .update(Some(&unsure), advanced(0.0))
            .expect("a track");
        assert!(
            after.measured && after.frames == track.frames + 1,
            "{after:?}"
        );
        assert!(after.dimensions.height_cm < 17.5, "{after:?}");
        assert!(after.height_sigma_cm.is_finite(), "{after:?}");
    }

    #[test]
    fn a_confirmed_track_takes_its_depth_and_height_from_the_fit_on_its_riser() {
        // Every frame's own fit reads 17 cm; the fit on the track's riser
        // reads 15 cm. Until the riser is confirmed the track asks for no
        // refit and adds the frame's own 17 cm; once it is, every frame
        // adds 15 cm, and the riser's x it asks about is the track's.
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        let mut asked_m = Vec::new();
        let mut heights_cm = Vec::new();
        for frame in 0..40 {
            let x_m = 3.0 - 0.02 * frame as f32;
            let track = tracker.update_following(Some(&fit_at(x_m)), None, |first_riser_x_m| {
                asked_m.push((x_m, first_riser_x_m));
                let mut refit = fit_at(first_riser_x_m);
                refit.dimensions.height_cm = 15.0;
                Some(refit)
            });
            heights_cm.push(track.map(|t| (t.distance_confirmed, t.dimensions.height_cm)));
        }
        let first_confirmed = heights_cm
            .iter()
            .position(|h| h.is_some_and(|(confirmed, _)| confirmed))
            .expect("the riser is confirmed");
        assert!(first_confirmed > 0, "{heights_cm:?}");
        assert_eq!(asked_m.len(), 40 - first_confirmed, "{asked_m:?}");
        for (x_m, asked_x_m) in &asked_m {
            assert!((x_m - asked_x_m).abs() < 1e-4, "{asked_m:?}");
        }
        // The frames before the confirmation added their own fits: the
        // first report is the mean of the lone unconfirmed 17 cm and the
        // first refit's 15 cm.
        let first_reported_cm = heights_cm[first_confirmed].unwrap().1;
        assert!((first_reported_cm - 16.0).abs() < 1e-3, "{heights_cm:?}");
        let last_cm = heights_cm.last().unwrap().unwrap().1;
        assert!((last_cm - 15.0).abs() < 0.1, "{heights_cm:?}");
    }

    #[test]
    fn the_imu_s_advance_carries_the_first_riser_across_a_swing() {
        // Stance: three fits of the first riser 2 m ahead, the radar
        // moving 5 cm per frame; a swing of 4 frames without a fit moves it
        // 0.8 m; the next stance's first fit is one riser late.
        let run = |with_odometry: bool| {
            let mut tracker = StaircaseTracker::new(TrackingConfig::default());
            let odometry = |advance_m: f64| advanced(advance_m).filter(|_| with_odometry);
            for frame in 0..3 {
                let advance_m = 0.05 * frame as f64;
                tracker.update(Some(&fit_at(2.0 - advance_m as f32)), odometry(advance_m));
            }
            let mut carried = Vec::new();
            for frame in 1..=4 {
                let advance_m = 0.1 + 0.2 * frame as f64;
                carried.push(tracker.update(None, odometry(advance_m)).unwrap());
            }
            let late = tracker.update(Some(&fit_at(2.0 - 0.9 + 0.29)), odometry(0.9));
            (carried, late.unwrap())
        };
        let (carried, late) = run(true);
        for (frame, track) in carried.iter().enumerate() {
            let (distance_m, sigma_m) = track.reported_distance().expect("carried by the IMU");
            let truth_m = 2.0 - 0.1 - 0.2 * (frame + 1) as f32;
            assert!(
                (distance_m - truth_m).abs() < 1e-5,
                "{distance_m} against {truth_m}"
            );
            assert!(!track.measured, "tracked only");
            assert!(sigma_m > 0.01 && sigma_m < 0.05, "{sigma_m}");
        }
        assert!(
            (late.first_riser_x_m - 1.1).abs() < 1e-5,
            "the late fit does not move the track: {late:?}"
        );
        let (carried, late) = run(false);
        assert!(carried
            .iter()
            .all(|track| track.reported_distance().is_none()));
        assert!(
            (late.first_riser_x_m - 1.39).abs() < 1e-5,
            "without the IMU the riser is re-acquired from the late fit: {late:?}"
        );
    }

    #[test]
    fn an_advance_of_another_epoch_carries_nothing() {
        // The IMU filter restarted during the swing: its advance starts
        // again and cannot be compared with the stance before.
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        for frame in 0..3 {
            let advance_m = 0.05 * frame as f64;
            tracker.update(Some(&fit_at(2.0 - advance_m as f32)), advanced(advance_m));
        }
        let restarted = Some(Odometry {
            advance_m: 0.3,
            velocity_mps: 0.0,
            epoch: 1,
        });
        let track = tracker.update(None, restarted).unwrap();
        assert_eq!(track.reported_distance(), None, "{track:?}");
    }

    #[test]
    fn a_lone_fit_is_no_track_and_is_forgotten_a_second_one_makes_it() {
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        assert_eq!(
            tracker.update(Some(&fit_at(2.0)), None),
            None,
            "one fit is no track"
        );
        for _ in 0..TENTATIVE_FRAMES {
            assert_eq!(tracker.update(None, None), None);
        }
        assert_eq!(
            tracker.update(Some(&fit_at(1.9)), None),
            None,
            "the lone fit was forgotten: this one starts again"
        );
        assert_eq!(tracker.update(None, None), None);
        let track = tracker
            .update(Some(&fit_at(1.85)), None)
            .expect("two fits: a track");
        assert_eq!(track.frames, 2);
        assert!(
            tracker.update(None, None).is_some(),
            "a track is carried on"
        );
    }

    #[test]
    fn the_first_riser_follows_the_likelier_error_of_the_fits() {
        // Riser 0 at 2.0 m, approached 5 cm per frame; depth 29 cm.
        let truth = |frame: u32| 2.0 - 0.05 * frame as f32;
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        tracker.update(Some(&fit_at(truth(0))), None);
        let track = tracker.update(Some(&fit_at(truth(1))), None).unwrap();
        assert!(
            track.distance_confirmed,
            "two frames on one riser: {track:?}"
        );
        // Two frames that take riser 1 for the first (the nearest riser
        // left the zero-Doppler slice) do not move a confirmed track: a
        // late fit is common, and the evidence for riser 0 is older but
        // stronger.
        for frame in 2..4 {
            let track = tracker
                .update(Some(&fit_at(truth(frame) + 0.29)), None)
                .unwrap();
            assert!(
                (track.first_riser_x_m - truth(frame)).abs() < 0.05,
                "{track:?}"
            );
        }
        // A track that started on riser 1 moves to riser 0 after two frames
        // that see riser 0: an early fit (clutter on the comb) is rare.
        let mut late = StaircaseTracker::new(TrackingConfig::default());
        late.update(Some(&fit_at(truth(0) + 0.29)), None);
        late.update(Some(&fit_at(truth(1))), None);
        let track = late.update(Some(&fit_at(truth(2))), None).unwrap();
        assert!((track.first_riser_x_m - truth(2)).abs() < 0.05, "{track:?}");
        assert!(track.distance_confirmed, "{track:?}");
    }

    #[test]
    fn a_lower_confirmation_probability_reports_a_reacquired_riser_at_once() {
        // A swing long enough to re-acquire the riser, then a single fit:
        // 0.69 probable, reported only where the setting allows it.
        let after_a_swing = |confirmed_probability: f32| {
            let mut tracker = StaircaseTracker::new(TrackingConfig {
                confirmed_probability,
                ..TrackingConfig::default()
            });
            tracker.update(Some(&fit_at(2.0)), None);
            tracker.update(Some(&fit_at(1.95)), None);
            for _ in 0..=REACQUIRE_AFTER_FRAMES {
                tracker.update(None, None);
            }
            tracker.update(Some(&fit_at(1.6)), None).unwrap()
        };
        let default = after_a_swing(TrackingConfig::default().confirmed_probability);
        assert!(!default.distance_confirmed, "{default:?}");
        assert_eq!(default.reported_distance(), None);
        let eager = after_a_swing(0.6);
        assert!(eager.distance_confirmed, "{eager:?}");
        assert!(eager.reported_distance().is_some());
    }

    #[test]
    fn a_second_fit_of_another_depth_does_not_confirm_a_lone_fit() {
        let mut tracker = StaircaseTracker::new(TrackingConfig::default());
        let with_depth = |depth_cm| StaircaseFit {
            dimensions: StairDimensions {
                depth_cm,
                height_cm: 7.0,
            },
            ..fit_at(2.5)
        };
        // Floor clutter and a wall that line up at 34.7 cm, then at 30.5 cm:
        // two lone fits, no staircase.
        assert_eq!(tracker.update(Some(&with_depth(34.7)), None), None);
        assert_eq!(tracker.update(Some(&with_depth(30.5)), None), None);
        // Within the confirming depth, the second fit makes the track.
        let track = tracker
            .update(Some(&with_depth(31.0)), None)
            .expect("a track");
        assert_eq!(track.frames, 2);
    }

    #[test]
    fn a_tracker_read_back_continues_as_the_saved_one_and_a_misfit_window_is_refused() {
        let config = TrackingConfig {
            window: 4,
            ..TrackingConfig::default()
        };
        let mut tracker = StaircaseTracker::new(config);
        for k in 0..10 {
            tracker.update(Some(&fit_at(2.0 - 0.01 * k as f32)), None);
        }
        let mut saved = serde_json::to_value(&tracker).unwrap();
        let read: StaircaseTracker = serde_json::from_value(saved.clone()).unwrap();
        let mut continued = StaircaseTracker::new(config);
        assert!(continued.continue_from(read));
        for k in 10..20 {
            let fit = fit_at(2.0 - 0.01 * k as f32);
            assert_eq!(
                continued.update(Some(&fit), None),
                tracker.update(Some(&fit), None)
            );
        }
        // Windows sized for 4 frames under settings that say 2.
        saved["config"]["window"] = 2.into();
        let misfit: StaircaseTracker = serde_json::from_value(saved).unwrap();
        let mut other = StaircaseTracker::new(TrackingConfig {
            window: 2,
            ..config
        });
        assert!(!other.continue_from(misfit));
        assert!(other.update(None, None).is_none(), "nothing changed");
    }

    #[test]
    fn the_tracked_sigma_keeps_the_tilt_of_the_flight_that_no_averaging_removes() {
        let config = TrackingConfig::default();
        let mut tracker = StaircaseTracker::new(config);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut track = None;
        for k in 0..config.window {
            let fit = StaircaseFit {
                dimensions: StairDimensions {
                    depth_cm: 30.0 + rng.random_range(-0.1..0.1),
                    height_cm: 18.0 + rng.random_range(-0.1..0.1),
                },
                first_riser_x_m: 3.0 - 0.01 * k as f32,
                risers: 4,
                depth_sigma_cm: 0.1,
                height_sigma_cm: 0.1,
                distance_sigma_m: 0.01,
            };
            track = tracker.update(Some(&fit), None);
        }
        let track = track.unwrap();
        // Many nearly identical frames: what remains is the shared tilt,
        // which moves the rise by d·δγ and the going by h·δγ.
        let tilt_rad = config.inclination_sigma_deg.to_radians();
        let height_floor_cm = 30.0 * tilt_rad;
        let depth_floor_cm = 18.0 * tilt_rad;
        assert!(
            (track.height_sigma_cm - height_floor_cm).abs() < 0.02,
            "{track:?}"
        );
        assert!(
            (track.depth_sigma_cm - depth_floor_cm).abs() < 0.02,
            "{track:?}"
        );
    }
}
