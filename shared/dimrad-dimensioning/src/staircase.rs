//! The staircase estimator: a model of the whole visible flight fitted to
//! every corner of a frame (beyond the paper, whose pair search is the
//! `initial` estimate).
//!
//! Model (radar frame after the inclination correction, floor at
//! y = −h_r): riser k stands at x_k = X₀ + k·d; its concave corner is at
//! y = −h_r + k·h and its nosing at −h_r + (k+1)·h. The two corners of one
//! riser lie within the array's angular resolution, so the radar shows one
//! peak somewhere up the span, at a blend that depends on the corners'
//! relative strength and phase. The model predicts the peak of riser k at
//! y = c + k·h + o_k·s: c is the first riser's peak (free, so the unknown
//! blend cannot bias h), o_k = 1 for a riser whose concave corner is hidden
//! behind the nosing below it (k·h > h_r: its nosing shows, with the riser
//! face under it, s higher up than the blend). What ties the fit to the
//! floor line: in a fit with hidden risers, their peaks, just below their
//! nosings (k + 1)·h above it whatever the blend of the visible risers
//! (c − h + s = −h_r − δ, δ the face's pull); in a fit without, a prior on c
//! (c − h/2 = −h_r, the first riser's peak halfway up its span). Both σ
//! grow with the first riser's distance, since an inclination error tilts
//! the whole frame. The prior on c counts in every fit's cost, which
//! chooses the first riser; the nosings in the cost of a fit that has
//! them. Nothing stands below the floor: a target below the floor line is
//! a floor-bounce image (mirrored about the floor, at
//! the same x), and the fit reflects it back to the corners it shows,
//! except on the first riser, whose nosing's image merges into its own
//! peak: that peak is taken where it is.
//! Floor clutter, walls and what is left of the images are outliers of a
//! robust loss.
//!
//! The fit:
//! 1. targets nearer than [`StaircaseConfig::min_range_m`] (clutter just
//!    below the radar) are dropped, those below the floor line reflected
//!    about it;
//! 2. the targets are grouped by x into riser candidates; every pair of
//!    candidates, m = 1 … 3 risers apart, proposes a comb (X, d), scored by
//!    how many candidates lie on it (a robust count) plus the soft depth
//!    prior, so the search cannot get stuck in a local optimum (a comb is
//!    given up once the candidates left cannot lift it above the best);
//! 3. the best comb is refined by iteratively reweighted least squares of
//!    x on the riser index (Tukey weights: outliers count for nothing);
//! 4. which riser is the first one is chosen by the height fit: for each
//!    candidate first riser, c, h and s are fitted by robust least squares
//!    to the targets' heights (started from the bottom, middle and top of
//!    the rise's prior range, the three side by side as lanes of one
//!    vector, the best kept), and the cost (unexplained targets, comb
//!    targets before the first riser, risers without a target, the priors)
//!    decides; soft priors over the code ranges of depth and height, never
//!    a hard box. A choice whose cost bound (what it leaves unexplained
//!    whatever the fit, with the targets of one riser too far apart in
//!    height for one peak) reaches the best so far is not fitted.
//!
//! ```
//! use dimrad_dimensioning::corners::Corner;
//! use dimrad_dimensioning::staircase::{StaircaseConfig, StaircaseFitter};
//!
//! // Four risers 29 cm apart and 18 cm high, 1.2 m ahead of a radar 45 cm
//! // above the floor: each shows one peak 60 % up its span (the fourth,
//! // hidden below, its nosing and the face under it, a centimetre lower),
//! // plus floor clutter.
//! let corner = |x_m: f32, y_m: f32| Corner { x_m, y_m, range_m: x_m.hypot(y_m), ..Corner::default() };
//! let (floor_m, depth_m, height_m) = (-0.45, 0.29, 0.18);
//! let mut corners: Vec<Corner> = (0..3)
//!     .map(|k| corner(1.2 + k as f32 * depth_m, floor_m + (k as f32 + 0.6) * height_m))
//!     .collect();
//! corners.push(corner(1.2 + 3.0 * depth_m, floor_m + 4.0 * height_m - 0.01));
//! corners.push(corner(0.8, floor_m));
//! let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
//! let fit = fitter.fit(&corners, 45.0).unwrap();
//! assert!((fit.dimensions.depth_cm - 29.0).abs() < 0.1);
//! assert!((fit.dimensions.height_cm - 18.0).abs() < 0.1);
//! assert!((fit.first_riser_x_m - 1.2).abs() < 0.005);
//! assert_eq!(fit.risers, 4);
//! ```

use serde::{Deserialize, Serialize};

use crate::corners::Corner;
use crate::StairDimensions;

/// Settings of the staircase estimator (`[dimensioning.staircase]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaircaseConfig {
    /// Targets nearer than this horizontal distance are clutter just below
    /// the radar, m.
    pub min_range_m: f32,
    /// Shortest and longest comb spacing the search proposes, cm (wider than
    /// the prior: the prior, not the search, decides).
    pub search_depth_min_cm: f32,
    /// See [`Self::search_depth_min_cm`].
    pub search_depth_max_cm: f32,
    /// Depths inside this range cost nothing (the building codes' going), cm.
    pub depth_prior_min_cm: f32,
    /// See [`Self::depth_prior_min_cm`].
    pub depth_prior_max_cm: f32,
    /// Heights inside this range cost nothing (the codes' rise), cm.
    pub height_prior_min_cm: f32,
    /// See [`Self::height_prior_min_cm`].
    pub height_prior_max_cm: f32,
    /// Outside a prior range, a distance of this many cm costs as much as
    /// half an unexplained target.
    pub prior_softness_cm: f32,
    /// A target further than this from its riser in x explains nothing
    /// (Tukey cut-off), cm.
    pub riser_tolerance_cm: f32,
    /// A target further than this from its modelled height explains nothing
    /// (Tukey cut-off), cm.
    pub height_tolerance_cm: f32,
    /// Weight of the prior that the peak sits midway up a riser's span
    /// (u = 0.5), in targets; it only matters when few risers show.
    pub blend_prior_weight: f32,
}

impl Default for StaircaseConfig {
    /// Code ranges going 22–37 cm and rise 12–22 cm, soft by 3 cm.
    fn default() -> Self {
        Self {
            min_range_m: 0.3,
            search_depth_min_cm: 16.0,
            search_depth_max_cm: 45.0,
            depth_prior_min_cm: 22.0,
            depth_prior_max_cm: 37.0,
            height_prior_min_cm: 12.0,
            height_prior_max_cm: 22.0,
            prior_softness_cm: 3.0,
            riser_tolerance_cm: 4.0,
            height_tolerance_cm: 8.0,
            blend_prior_weight: 0.05,
        }
    }
}

/// The staircase model fitted to one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaircaseFit {
    /// Depth and height, cm.
    pub dimensions: StairDimensions,
    /// Horizontal distance from the radar to the first riser, m.
    pub first_riser_x_m: f32,
    /// Risers the targets show (with at least one target on them).
    pub risers: u32,
    /// Standard error of the depth from the fit's residuals, cm.
    pub depth_sigma_cm: f32,
    /// Standard error of the height from the fit's residuals, cm.
    pub height_sigma_cm: f32,
    /// Standard error of the first riser's distance, m.
    pub distance_sigma_m: f32,
}

#[derive(Debug, Clone, Copy, Default)]
struct Point {
    x_m: f32,
    /// Height with a target below the floor line reflected about it (the
    /// corner that a floor-bounce image shows).
    y_m: f32,
    /// Height as seen: the first riser's own peak, whose nosing's image is
    /// merged into it, is taken where it is.
    seen_y_m: f32,
    /// Index on the current comb (relative to the comb's anchor).
    index: i32,
    /// Tukey weight in x (0: not on the comb).
    weight_x: f32,
}

/// A target on the comb (x weight above 0), for the height fit.
#[derive(Debug, Clone, Copy, Default)]
struct OnComb {
    x_m: f32,
    /// As [`Point::y_m`].
    y_m: f32,
    /// As [`Point::seen_y_m`].
    seen_y_m: f32,
    /// Index on the comb (relative to the comb's anchor).
    index: i32,
    /// Tukey weight in x.
    weight_x: f32,
}

impl OnComb {
    /// The height the fit models for this target with riser `first` as
    /// the first riser: `y_m`, reflected about the floor line, or on the
    /// first riser `seen_y_m`. The first riser's concave corner lies on the
    /// floor line, and its nosing's floor-bounce image a rise below it, at
    /// the same x and within the angular resolution: the three merge into
    /// one peak anywhere from a rise below the floor line to a rise above,
    /// which is no image of a corner above the floor and is taken as seen.
    /// Reflected, its peaks below the floor line sat higher up the span than
    /// the other risers' peaks, and the slope over few risers read the
    /// height low. Any other riser's image lies at least two rises below the
    /// riser's own corners, a separate target, and is reflected.
    fn height_m(&self, first: i32) -> f32 {
        if self.index == first {
            self.seen_y_m
        } else {
            self.y_m
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Candidate {
    x_m: f32,
}

/// The estimator; every buffer is reserved at construction.
#[derive(Debug, Clone)]
pub struct StaircaseFitter {
    config: StaircaseConfig,
    points: Vec<Point>,
    on_comb: Vec<OnComb>,
    /// Per target of `on_comb`: the height outliers of its riser and the
    /// risers beyond.
    height_outliers_from: Vec<OutliersFrom>,
    /// The distinct riser indices of `on_comb`, increasing.
    riser_indices: Vec<i32>,
    candidates: Vec<Candidate>,
    /// The choices of the first riser of the last `best_first_riser`.
    choices: Vec<FirstRiserChoice>,
    /// What [`StaircaseFitter::refit_from_riser`] needs of the last fit.
    last_comb: Option<LastComb>,
}

/// The last frame's comb and fit.
#[derive(Debug, Clone, Copy)]
struct LastComb {
    floor_m: f32,
    /// The first riser the frame chose, as an index on the comb.
    first: i32,
    fit: StaircaseFit,
}

/// 1 − (r/c)² inside Tukey's cut-off c, 0 outside, from c's reciprocal
/// `per_c` (without a branch or a division: half the targets of a frame
/// can be outliers, and the fits evaluate it thousands of times a frame).
fn tukey_inside(r: f32, per_c: f32) -> f32 {
    let q = r * per_c;
    (1.0 - q * q).max(0.0)
}

/// Tukey's biweight: the weight of a residual `r`, for a cut-off of
/// 1/`per_c`.
fn tukey_weight(r: f32, per_c: f32) -> f32 {
    let t = tukey_inside(r, per_c);
    t * t
}

/// Tukey's loss normalised to 1 for an outlier, for a cut-off of
/// 1/`per_c`.
fn tukey_loss(r: f32, per_c: f32) -> f32 {
    let t = tukey_inside(r, per_c);
    1.0 - t * t * t
}

/// A nearest integer to `x`, without a branch or a library call (so that
/// the comb search runs side by side). At a tie (x midway between two
/// integers) either may come out: a point midway between two teeth of a
/// comb is as far from both, and so is a riser midway between two.
/// Exact for |x| < 2²², within one beyond (a riser millions of spacings
/// away); NaN stays NaN.
fn nearest_integer(x: f32) -> f32 {
    // Adding 1.5·2²³ leaves no fraction bits: the addition rounds.
    const SHIFT: f32 = 12_582_912.0;
    (x + SHIFT) - SHIFT
}

/// Candidates scored side by side in the comb search.
const COMB_LANES: usize = 4;

/// The variance of the floor-line prior on the first riser's peak, m²:
/// the blend's (a third of the rise `height_m`) and the tilt's
/// (`tilt_m`), independent.
fn floor_prior_variance_m2(height_m: f32, tilt_m: f32) -> f32 {
    let blend_m = height_m / 3.0;
    blend_m * blend_m + tilt_m * tilt_m
}

/// The variance of the nosing line (a hidden riser's peak,
/// `NOSING_OFFSET_CM` below its nosing (n + 1)·h above the floor line), m²:
/// the peak's own (`NOSING_SIGMA_CM`) and the tilt's (`tilt_m`),
/// independent.
fn nosing_line_variance_m2(tilt_m: f32) -> f32 {
    let nosing_m = NOSING_SIGMA_CM / 100.0;
    nosing_m * nosing_m + tilt_m * tilt_m
}

/// Cost of `value` outside `[min, max]` with softness `soft` (0 inside).
fn soft_prior(value: f32, min: f32, max: f32, soft: f32) -> f32 {
    let outside = value - value.clamp(min, max);
    0.5 * (outside / soft).powi(2)
}

/// The cost of what the model does not explain: a target off the model
/// (the Tukey loss of an outlier), a target on the comb before the first
/// riser (clutter taken for no riser), and a riser between the first and
/// the furthest one seen without any target. One unit each: the model has
/// no reason to expect clutter to line up with the risers, so calling a
/// target on the comb clutter is no cheaper than any other outlier (at half
/// the cost, the fit called the first riser's peak clutter whenever the
/// floor-bounce image pulled it below the floor line, and started one riser
/// late in a quarter of the frames).
const UNEXPLAINED_COST: f32 = 1.0;

/// A fit whose height lies this many prior softnesses outside the code
/// range is no staircase (a 40 cm "rise" is a wall and a floor), and gives
/// no estimate; within, the soft prior decides.
const IMPLAUSIBLE_SOFTNESSES: f32 = 2.0;

/// More than the rounding error of a sum of a few dozen costs of order 1:
/// a lower bound above the best cost by this much cannot win.
const COST_ROUNDING: f32 = 1e-3;

/// Most risers before a riser seen that may show no target, from the
/// first riser on (in swing the nearest risers leave the zero-Doppler bin
/// first; a riser seen can be clutter, with the first riser unseen behind
/// it).
const MAX_UNSEEN_FIRST_RISERS: i32 = 3;

/// σ of a peak's height about the model (blend jitter and noise), cm.
const OBSERVATION_SIGMA_CM: f32 = 3.0;

/// Most iterations of a robust height fit (the first unweighted, the rest
/// reweighted). With the nosing line, four leave the estimates where six
/// did (validation seeds 1–3 under every physics of `config/sim/`: fused
/// height MAE within 0.03 cm either way, well inside its standard error)
/// and spare up to a third of their iterations; a fit that has not
/// converged to 0.1 mm by then keeps its last step.
const HEIGHT_FIT_ITERATIONS: usize = 4;

/// How far a hidden riser's peak sits below its nosing, cm. With the
/// concave corner behind the nosing below, what shows is the nosing and the
/// riser face under it, which can only pull the peak down: by 0.3 cm where
/// the nosings outshine the faces to 1.7 cm where the faces or the concave
/// corners outshine them (the mean offsets over validation seeds 1–3 under
/// the scattering files of `config/sim/`, measured with the true
/// inclination); this is the middle of that range. Taken as 0, the fused
/// height read 0.10 cm lower over validation seeds 1–3 and 0.12 cm lower
/// over seeds 4–6 (docs/dimensioning.md).
const NOSING_OFFSET_CM: f32 = 1.0;

/// σ of a hidden riser's peak about `NOSING_OFFSET_CM` below its nosing,
/// cm: how much the face's pull varies from staircase to staircase.
const NOSING_SIGMA_CM: f32 = 2.0;

/// σ of the inclination's error that tilts the whole frame, rad (the
/// filter's error is about 1° MAE, docs/dimensioning.md; 2° covers most
/// frames).
const TILT_SIGMA_RAD: f32 = 0.035;

/// The comb's least-squares line and the sums its spacing's σ needs.
#[derive(Debug, Clone, Copy)]
struct CombLine {
    anchor_m: f32,
    depth_m: f32,
    /// Σw over the points fitted.
    weight_sum: f32,
    /// Σw·Σwk² − (Σwk)².
    determinant: f32,
}

/// What the height fit made of one choice of the first riser.
#[derive(Debug, Clone, Copy)]
struct HeightFit {
    height_m: f32,
    cost: f32,
    sigma_m: f32,
}

impl StaircaseFitter {
    /// An estimator for frames of at most `max_targets` targets.
    pub fn new(config: StaircaseConfig, max_targets: usize) -> Self {
        Self {
            config,
            points: Vec::with_capacity(max_targets),
            on_comb: Vec::with_capacity(max_targets),
            height_outliers_from: Vec::with_capacity(max_targets),
            riser_indices: Vec::with_capacity(max_targets),
            candidates: Vec::with_capacity(max_targets),
            choices: Vec::with_capacity(max_targets * (MAX_UNSEEN_FIRST_RISERS as usize + 1)),
            last_comb: None,
        }
    }

    /// Fits the model to `corners` seen from a radar `radar_height_cm`
    /// above the floor; `None` when fewer than two risers show.
    pub fn fit(&mut self, corners: &[Corner], radar_height_cm: f32) -> Option<StaircaseFit> {
        self.last_comb = None;
        let floor_m = -radar_height_cm / 100.0;
        self.collect_points(corners, floor_m);
        self.collect_candidates();
        let (anchor_m, depth_m) = self.best_comb()?;
        let (mut anchor_m, mut depth_m) = (anchor_m, depth_m);
        for _ in 0..3 {
            self.assign(anchor_m, depth_m);
            (anchor_m, depth_m) = self.refine_comb(anchor_m, depth_m, i32::MIN)?;
        }
        self.assign(anchor_m, depth_m);
        self.collect_on_comb();
        let (first, height) = self.best_first_riser(floor_m, depth_m)?;
        let fit = self.finish(first, height)?;
        self.last_comb = Some(LastComb {
            floor_m,
            first,
            fit,
        });
        Some(fit)
    }

    /// The last frame's fit again, with the first riser the comb's tooth
    /// nearest `first_riser_x_m` (the track's, which many frames vote for)
    /// instead of the one the frame chose alone; the same fit when that is
    /// the frame's own choice, `None` when there was no fit or that riser
    /// gives none (fewer than two risers from it, or no plausible height).
    pub fn refit_from_riser(&mut self, first_riser_x_m: f32) -> Option<StaircaseFit> {
        let last = self.last_comb?;
        let StaircaseFit {
            first_riser_x_m: chosen_x_m,
            dimensions,
            ..
        } = last.fit;
        let depth_m = dimensions.depth_cm / 100.0;
        let first = last.first + nearest_integer((first_riser_x_m - chosen_x_m) / depth_m) as i32;
        if first == last.first {
            return Some(last.fit);
        }
        let risers = self.risers_from(first);
        if risers < 2 {
            return None;
        }
        let unseen = self.unseen_risers(first, risers);
        let start = self.on_comb.partition_point(|p| p.index < first);
        let height = self.best_height_fit(first, last.floor_m, unseen, &self.on_comb[start..])?;
        self.finish(first, height)
    }

    /// The fit with riser `first` as the first riser and its `height`
    /// fit; `None` when it shows no staircase.
    fn finish(&self, first: i32, height: HeightFit) -> Option<StaircaseFit> {
        let (anchor_m, depth_m, depth_sigma_m) = self.comb_fit(first)?;
        let risers = self.risers_from(first);
        let implausible = |value_cm: f32, min_cm: f32, max_cm: f32| {
            let soft_cm = self.config.prior_softness_cm;
            value_cm < min_cm - IMPLAUSIBLE_SOFTNESSES * soft_cm
                || value_cm > max_cm + IMPLAUSIBLE_SOFTNESSES * soft_cm
        };
        let config = &self.config;
        // Most risers of the flight between the first and the furthest seen
        // must show: a few targets that happen to fall on a comb with more
        // gaps than teeth are no staircase.
        if risers < 2
            || self.unseen_risers(first, risers) >= risers
            || implausible(
                height.height_m * 100.0,
                config.height_prior_min_cm,
                config.height_prior_max_cm,
            )
        {
            return None;
        }
        let first_riser_x_m = anchor_m + first as f32 * depth_m;
        Some(StaircaseFit {
            dimensions: StairDimensions {
                depth_cm: depth_m * 100.0,
                height_cm: height.height_m * 100.0,
            },
            first_riser_x_m,
            risers,
            depth_sigma_cm: depth_sigma_m * 100.0,
            height_sigma_cm: height.sigma_m * 100.0,
            distance_sigma_m: self.distance_sigma_m(first, anchor_m, depth_m),
        })
    }

    /// The targets beyond the clutter range, sorted by x, with every one
    /// below the floor line `floor_m` reflected about it: the floor-bounce
    /// image of a corner lies as far below the floor as the corner above it
    /// (at the same x). The height fit takes the first riser's own peak as
    /// seen ([`Point::seen_y_m`]).
    fn collect_points(&mut self, corners: &[Corner], floor_m: f32) {
        self.points.clear();
        for corner in corners.iter().take(self.points.capacity()) {
            if corner.x_m < self.config.min_range_m || !corner.y_m.is_finite() {
                continue;
            }
            self.points.push(Point {
                x_m: corner.x_m,
                seen_y_m: corner.y_m,
                y_m: if corner.y_m < floor_m {
                    2.0 * floor_m - corner.y_m
                } else {
                    corner.y_m
                },
                ..Point::default()
            });
        }
        self.points.sort_unstable_by(|a, b| a.x_m.total_cmp(&b.x_m));
    }

    /// Riser candidates: runs of targets within one riser tolerance in x.
    fn collect_candidates(&mut self) {
        let width_m = self.config.riser_tolerance_cm / 100.0;
        self.candidates.clear();
        let mut start = 0;
        while start < self.points.len() {
            let first_x = self.points[start].x_m;
            let mut end = start + 1;
            while end < self.points.len() && self.points[end].x_m - first_x < width_m {
                end += 1;
            }
            let sum: f32 = self.points[start..end].iter().map(|p| p.x_m).sum();
            self.candidates.push(Candidate {
                x_m: sum / (end - start) as f32,
            });
            start = end;
        }
    }

    /// The comb (anchor, spacing) that the most riser candidates lie on.
    fn best_comb(&self) -> Option<(f32, f32)> {
        let config = &self.config;
        let per_tolerance = 100.0 / config.riser_tolerance_cm;
        let (search_min_m, search_max_m) = (
            config.search_depth_min_cm / 100.0,
            config.search_depth_max_cm / 100.0,
        );
        let mut best: Option<(f32, f32, f32)> = None;
        for (a, low) in self.candidates.iter().enumerate() {
            for high in &self.candidates[a + 1..] {
                for apart in 1..=3 {
                    let depth_m = (high.x_m - low.x_m) / apart as f32;
                    if !(search_min_m..=search_max_m).contains(&depth_m) {
                        continue;
                    }
                    let prior = soft_prior(
                        depth_m * 100.0,
                        config.depth_prior_min_cm,
                        config.depth_prior_max_cm,
                        config.prior_softness_cm,
                    );
                    // Each candidate adds at most 1: a comb that cannot beat
                    // the best even if every candidate left lay on it is
                    // given up (checked after every few candidates, which
                    // are summed side by side).
                    let best_score = best.map_or(f32::NEG_INFINITY, |(s, _, _)| s);
                    let mut support = 0.0f32;
                    let mut left = self.candidates.len() as f32;
                    let mut hopeless = false;
                    let per_depth = 1.0 / depth_m;
                    let on_tooth = |c: &Candidate| {
                        let offset = (c.x_m - low.x_m) * per_depth;
                        let residual_m = (offset - nearest_integer(offset)) * depth_m;
                        tukey_inside(residual_m, per_tolerance)
                    };
                    let (chunks, rest) = self.candidates.as_chunks::<COMB_LANES>();
                    for chunk in chunks {
                        let lanes = chunk.map(|c| on_tooth(&c));
                        support += lanes.iter().sum::<f32>();
                        left -= COMB_LANES as f32;
                        if support + left - prior < best_score - COST_ROUNDING {
                            hopeless = true;
                            break;
                        }
                    }
                    if hopeless {
                        continue;
                    }
                    support += rest.iter().map(on_tooth).sum::<f32>();
                    let score = support - prior;
                    if best.is_none_or(|(s, _, _)| score > s) {
                        best = Some((score, low.x_m, depth_m));
                    }
                }
            }
        }
        best.map(|(_, anchor_m, depth_m)| (anchor_m, depth_m))
    }

    /// Puts every point on its nearest tooth of the comb with its x weight.
    fn assign(&mut self, anchor_m: f32, depth_m: f32) {
        let per_tolerance = 100.0 / self.config.riser_tolerance_cm;
        let per_depth = 1.0 / depth_m;
        for point in &mut self.points {
            let offset = (point.x_m - anchor_m) * per_depth;
            let index = nearest_integer(offset);
            point.index = index as i32;
            point.weight_x = tukey_weight((offset - index) * depth_m, per_tolerance);
        }
    }

    /// Weighted least squares of x on the index over the points with index
    /// ≥ `first`: (anchor, spacing); `None` when the indices do not span.
    fn refine_comb(&self, anchor_m: f32, depth_m: f32, first: i32) -> Option<(f32, f32)> {
        self.comb_line(first)
            .map(|line| (line.anchor_m, line.depth_m))
            .or(Some((anchor_m, depth_m)))
            .filter(|(_, d)| *d > 0.0)
    }

    /// The comb's weighted least-squares line over the points with index
    /// ≥ `first`; `None` when the indices do not span or the spacing is
    /// not positive.
    fn comb_line(&self, first: i32) -> Option<CombLine> {
        let (mut sw, mut sk, mut sx, mut skk, mut skx) = (0.0f32, 0.0, 0.0, 0.0, 0.0);
        for p in self.points.iter().filter(|p| p.index >= first) {
            let (w, k) = (p.weight_x, p.index as f32);
            sw += w;
            sk += w * k;
            sx += w * p.x_m;
            skk += w * k * k;
            skx += w * k * p.x_m;
        }
        let determinant = sw * skk - sk * sk;
        if sw <= 0.0 || determinant <= 1e-6 * sw * sw {
            return None;
        }
        let depth_m = (sw * skx - sk * sx) / determinant;
        let anchor_m = (sx - depth_m * sk) / sw;
        (depth_m > 0.0).then_some(CombLine {
            anchor_m,
            depth_m,
            weight_sum: sw,
            determinant,
        })
    }

    /// The comb fit over points with index ≥ `first`: anchor, spacing and
    /// the spacing's standard error, m.
    fn comb_fit(&self, first: i32) -> Option<(f32, f32, f32)> {
        let CombLine {
            anchor_m,
            depth_m,
            weight_sum,
            determinant,
        } = self.comb_line(first)?;
        let residual: f32 = self
            .points
            .iter()
            .filter(|p| p.index >= first)
            .map(|p| p.weight_x * (p.x_m - anchor_m - depth_m * p.index as f32).powi(2))
            .sum();
        let dof = (weight_sum - 2.0).max(1.0);
        let variance_m2 = (residual / dof).max(1e-4f32.powi(2));
        let depth_sigma_m = (variance_m2 * weight_sum / determinant).sqrt();
        Some((anchor_m, depth_m, depth_sigma_m))
    }

    /// The first riser's distance's standard error from the comb fit, m.
    fn distance_sigma_m(&self, first: i32, anchor_m: f32, depth_m: f32) -> f32 {
        let (mut sw, mut sk, mut skk, mut residual) = (0.0f32, 0.0, 0.0, 0.0);
        for p in self.points.iter().filter(|p| p.index >= first) {
            let (w, k) = (p.weight_x, (p.index - first) as f32);
            sw += w;
            sk += w * k;
            skk += w * k * k;
            residual += w * (p.x_m - anchor_m - depth_m * p.index as f32).powi(2);
        }
        let det = (sw * skk - sk * sk).max(1e-6);
        let variance_m2 = (residual / (sw - 2.0).max(1.0)).max(1e-4f32.powi(2));
        (variance_m2 * skk / det).sqrt()
    }

    /// Risers from `first` to the furthest seen without a target on them,
    /// given the `risers_from_first` that have one.
    fn unseen_risers(&self, first: i32, risers_from_first: u32) -> u32 {
        let highest = self.on_comb.last().map_or(first, |p| p.index);
        let span = (highest - first + 1).clamp(0, 64) as u32;
        span - risers_from_first
    }

    /// Distinct risers with a target on them, from riser `first` on (to
    /// the 64th, as [`StaircaseFitter::unseen_risers`] counts).
    fn risers_from(&self, first: i32) -> u32 {
        let from = self.riser_indices.partition_point(|&i| i < first);
        let to = self
            .riser_indices
            .partition_point(|&i| i < first.saturating_add(64));
        (to - from) as u32
    }

    /// Chooses the first riser among the comb's indices by the height fit:
    /// any riser seen, or up to [`MAX_UNSEEN_FIRST_RISERS`] unseen ones
    /// before one, from which at least two risers are seen. Branch and
    /// bound: each choice has a lower bound of its cost that needs no fit,
    /// and the choices are fitted from the least bound up, so that the
    /// likeliest set the best cost early and the bound spares fitting the
    /// others. Equal costs go to the choice nearest the nearest riser
    /// seen, the order does not change the choice.
    fn best_first_riser(&mut self, floor_m: f32, depth_m: f32) -> Option<(i32, HeightFit)> {
        let lowest = self.on_comb.first()?.index;
        let config = &self.config;
        let depth_cost = soft_prior(
            depth_m * 100.0,
            config.depth_prior_min_cm,
            config.depth_prior_max_cm,
            config.prior_softness_cm,
        );
        self.choices.clear();
        let mut next_first = i32::MIN;
        for k in 0..self.riser_indices.len() {
            let seen = self.riser_indices[k];
            for first in seen.saturating_sub(MAX_UNSEEN_FIRST_RISERS).max(next_first)..=seen {
                if let Some(choice) = self.first_riser_choice(first, lowest, depth_cost) {
                    self.choices.push(choice);
                }
            }
            next_first = seen.saturating_add(1);
        }
        self.choices
            .sort_unstable_by(|a, b| a.bound.total_cmp(&b.bound).then(a.rank.cmp(&b.rank)));
        let mut best: Option<(FirstRiserChoice, HeightFit)> = None;
        for k in 0..self.choices.len() {
            let choice = self.choices[k];
            if best.is_some_and(|(_, b)| {
                choice.least_cost >= b.cost || choice.bound > b.cost + COST_ROUNDING
            }) {
                continue;
            }
            let on_first = &self.on_comb[choice.start..];
            let Some(fit) = self.best_height_fit(choice.first, floor_m, choice.unseen, on_first)
            else {
                continue;
            };
            let cost = fit.cost + depth_cost;
            if best.is_none_or(|(c, b)| cost < b.cost || (cost == b.cost && choice.rank < c.rank)) {
                best = Some((choice, HeightFit { cost, ..fit }));
            }
        }
        best.map(|(choice, fit)| (choice.first, fit))
    }

    /// Riser `first` as the first riser, with what it costs whatever the
    /// height fit makes of it: its unseen risers, the targets it leaves
    /// unexplained outright, the depth's prior, and on each riser the
    /// targets too far apart in height for one peak to explain; `None`
    /// when fewer than two risers are seen from it. `lowest` is the
    /// nearest riser seen.
    fn first_riser_choice(
        &self,
        first: i32,
        lowest: i32,
        depth_cost: f32,
    ) -> Option<FirstRiserChoice> {
        let risers = self.risers_from(first);
        if risers < 2 {
            return None;
        }
        let unseen = self.unseen_risers(first, risers);
        let start = self.on_comb.partition_point(|p| p.index < first);
        // Off the comb, or on it before the first riser.
        let unexplained = (self.points.len() - self.on_comb.len() + start) as u32;
        let least_cost = UNEXPLAINED_COST * (unseen + unexplained) as f32 + depth_cost;
        let height_outliers = self.height_outliers_from.get(start).map_or(0, |from| {
            if self.on_comb[start].index == first {
                from.riser_first
            } else {
                from.riser_later
            }
        });
        // The nearest riser seen first, then outwards from it, the one
        // before ahead of the one after.
        let away = first.abs_diff(lowest).saturating_mul(2);
        let rank = if first >= lowest { away } else { away - 1 };
        Some(FirstRiserChoice {
            first,
            unseen,
            start,
            least_cost,
            bound: least_cost + UNEXPLAINED_COST * height_outliers as f32,
            rank,
        })
    }

    /// The comb's targets (those with an x weight), in order of their
    /// riser index (the points are sorted by x), for the riser counts and
    /// the height fit on the comb of the last `assign`; the distinct riser
    /// indices among them; and for each of them the height outliers of its
    /// riser and those beyond.
    fn collect_on_comb(&mut self) {
        self.on_comb.clear();
        self.on_comb.extend(
            self.points
                .iter()
                .filter(|p| p.weight_x > 0.0)
                .map(|p| OnComb {
                    x_m: p.x_m,
                    y_m: p.y_m,
                    seen_y_m: p.seen_y_m,
                    index: p.index,
                    weight_x: p.weight_x,
                }),
        );
        self.riser_indices.clear();
        self.riser_indices.extend(
            self.on_comb
                .chunk_by(|a, b| a.index == b.index)
                .map(|riser| riser[0].index),
        );
        // Wider than twice the tolerance by far more than the rounding of
        // a residual, so that the count is a bound.
        let window_m = 2.0 * self.config.height_tolerance_cm / 100.0 + 1e-5;
        self.height_outliers_from.clear();
        self.height_outliers_from
            .resize(self.on_comb.len(), OutliersFrom::default());
        let (mut end, mut beyond) = (self.on_comb.len(), 0);
        for riser in self.on_comb.chunk_by(|a, b| a.index == b.index).rev() {
            let first = riser[0].index;
            let from = OutliersFrom {
                riser_first: beyond + height_outliers(riser, window_m, |p| p.height_m(first)),
                riser_later: beyond + height_outliers(riser, window_m, |p| p.y_m),
            };
            beyond = from.riser_later;
            let start = end - riser.len();
            self.height_outliers_from[start..end].fill(from);
            end = start;
        }
    }

    /// The best of the robust height fits started from the bottom, the
    /// middle and the top of the rise's prior range. The fit is not convex:
    /// from one start far from the truth it calls the risers that disagree
    /// with the start outliers, and that start would decide.
    fn best_height_fit(
        &self,
        first: i32,
        floor_m: f32,
        unseen: u32,
        on_first: &[OnComb],
    ) -> Option<HeightFit> {
        let config = &self.config;
        let (min_m, max_m) = (
            config.height_prior_min_cm / 100.0,
            config.height_prior_max_cm / 100.0,
        );
        let first_x_m = on_first
            .iter()
            .map(|p| p.x_m - (p.index - first) as f32 * 0.3)
            .fold(f32::INFINITY, f32::min)
            .max(0.5);
        let problem = HeightProblem {
            first,
            floor_m,
            tilt_m: first_x_m * TILT_SIGMA_RAD,
            unseen,
            on_first,
        };
        // The fourth lane repeats the third start; its fit is not used.
        let starts = [min_m, 0.5 * (min_m + max_m), max_m, max_m];
        self.fit_heights(&problem, starts)[..STARTS]
            .iter()
            .flatten()
            .copied()
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
    }

    /// Robust fits, one per lane from a rise of `initial_height_m`, with
    /// riser `first` as the first riser of the model
    /// y = c + n·h + o·s (n the riser's index from the first, o = 1 for a
    /// riser whose concave corner is hidden: it shows its nosing and the
    /// face under it, higher up its span than the blend of both corners).
    /// The intercept c is the first riser's peak: the floor line plus half
    /// a rise, give or take the blend (h/3) and the tilt the inclination's
    /// error adds at that range (`c`'s prior widens with distance), in a
    /// fit without hidden risers; a fit with them is tied to the floor by
    /// their nosings (c − h + s = floor − δ, the face's pull) instead. Its
    /// cost includes the comb's targets before the first riser (clutter
    /// that falls on the comb, a coincidence) and the risers from the first
    /// to the last seen that show no target (a missed detection, another
    /// coincidence).
    ///
    /// The lanes run in lockstep, each with the arithmetic of a fit of its
    /// own (the compiler turns the lanes into vector instructions); a lane
    /// that has converged or failed keeps its result while the others go
    /// on.
    fn fit_heights(
        &self,
        problem: &HeightProblem,
        initial_height_m: Lanes,
    ) -> [Option<HeightFit>; LANES] {
        let config = &self.config;
        let HeightProblem {
            first,
            floor_m,
            tilt_m,
            unseen,
            on_first,
        } = *problem;
        let per_cut_off = 100.0 / config.height_tolerance_cm;
        let radar_height_m = -floor_m;
        let observation_sigma_m = OBSERVATION_SIGMA_CM / 100.0;
        let blend_weight = config.blend_prior_weight;
        let nosing_variance_m2 = nosing_line_variance_m2(tilt_m);
        // Where c − h + s puts a hidden riser's peak: a rise above the
        // floor line for each riser, less the face's pull.
        let nosing_line_m = floor_m - NOSING_OFFSET_CM / 100.0;
        let nosing_line_weight = observation_sigma_m * observation_sigma_m / nosing_variance_m2;
        let mut state = [LaneState::Running; LANES];
        let mut c = lanes(|l| floor_m + 0.5 * initial_height_m[l]);
        let mut h = initial_height_m;
        let mut s = [0.0f32; LANES];
        // The last iteration's weight sum and the inverse normal matrix's
        // height entry give the height's σ.
        let mut sw_last = [0.0f32; LANES];
        let mut height_variance_factor = [0.0f32; LANES];
        // Whether the last iteration's fit had hidden risers (1) or not (0).
        let mut hidden_last = [0.0f32; LANES];
        for iteration in 0..HEIGHT_FIT_ITERATIONS {
            // The normal equations of the rows (1, n, o), summed by hand:
            // N = Σ w·rowᵀrow, b = Σ w·y·row; o is 0 or 1, so o² = o.
            let lanes_now = LaneFits {
                c,
                h,
                s,
                first,
                radar_height_m,
                per_cut_off,
                robust: iteration > 0,
            };
            let mut sums = NormalSums::default();
            for riser in on_first.chunk_by(|a, b| a.index == b.index) {
                sums.add_riser(riser, &lanes_now);
            }
            let NormalSums {
                sw,
                swn,
                swnn,
                swy,
                swyn,
                swo,
                swno,
                swyo,
            } = sums;
            // Priors as pseudo-observations, in units of one target:
            // s − h/2 = 0 (weak), and one tie to the floor line. A fit with
            // hidden risers takes c − h + s = floor − δ (σ: the face's pull
            // and the tilt): a hidden riser shows its nosing, (n + 1)·h
            // above the floor line whatever the blend of the visible
            // risers, pulled δ down by the face under it. A fit without
            // them takes c − h/2 = floor (σ: blend and tilt): the first
            // riser's peak halfway up its span, an assumption on the blend
            // that the nosing line does not need and that pulls the height
            // toward it. Both stay in the cost, where the floor tells which
            // riser is the first.
            let hidden = lanes(|l| if swo[l] > 0.0 { 1.0 } else { 0.0 });
            let floor_weight = lanes(|l| {
                (1.0 - hidden[l]) * observation_sigma_m * observation_sigma_m
                    / floor_prior_variance_m2(h[l].max(0.05), tilt_m)
            });
            let nosing_weight = lanes(|l| hidden[l] * nosing_line_weight);
            let normal = Symmetric3 {
                m11: lanes(|l| sw[l] + floor_weight[l] + nosing_weight[l]),
                m12: lanes(|l| swn[l] + floor_weight[l] * -0.5 - nosing_weight[l]),
                m13: lanes(|l| swo[l] + nosing_weight[l]),
                m22: lanes(|l| {
                    swnn[l]
                        + floor_weight[l] * -0.5 * -0.5
                        + blend_weight * -0.5 * -0.5
                        + nosing_weight[l]
                }),
                m23: lanes(|l| swno[l] + blend_weight * -0.5 - nosing_weight[l]),
                m33: lanes(|l| swo[l] + blend_weight + nosing_weight[l]),
            };
            let rhs = [
                lanes(|l| swy[l] + floor_weight[l] * floor_m + nosing_weight[l] * nosing_line_m),
                lanes(|l| {
                    swyn[l] + floor_weight[l] * floor_m * -0.5 - nosing_weight[l] * nosing_line_m
                }),
                lanes(|l| swyo[l] + nosing_weight[l] * nosing_line_m),
            ];
            let (inverse, determinant) = normal.inverse();
            let solution = inverse.times(rhs);
            for l in 0..LANES {
                if state[l] != LaneState::Running {
                    continue;
                }
                let new = solution.map(|parameter| parameter[l]);
                if sw[l] <= 0.0
                    || determinant[l] == 0.0
                    || !new.iter().all(|v| v.is_finite())
                    || new[1] <= 0.0
                {
                    state[l] = LaneState::Failed;
                    continue;
                }
                let change_m = [c[l], h[l], s[l]]
                    .iter()
                    .zip(new)
                    .map(|(old, new)| (new - old).abs())
                    .fold(0.0, f32::max);
                [c[l], h[l], s[l]] = new;
                (sw_last[l], height_variance_factor[l]) = (sw[l], inverse.m22[l]);
                hidden_last[l] = hidden[l];
                // Converged (to a tenth of a millimetre, a hundredth of the
                // per-frame error): more iterations change nothing that
                // shows.
                if iteration > 0 && change_m < 1e-4 {
                    state[l] = LaneState::Converged;
                }
            }
            if !state.contains(&LaneState::Running) {
                break;
            }
        }
        // The cost: the priors, the unseen risers, the targets off the
        // model (off the comb or before the first riser: one unit each) and
        // the Tukey loss of those on it; with the spread of the residuals.
        let h_m = lanes(|l| h[l].max(0.05));
        let off_model = (self.points.len() - on_first.len()) as f32;
        let mut cost = lanes(|l| {
            soft_prior(
                h[l] * 100.0,
                config.height_prior_min_cm,
                config.height_prior_max_cm,
                config.prior_softness_cm,
            ) + 0.5 * (c[l] - 0.5 * h_m[l] - floor_m).powi(2)
                / floor_prior_variance_m2(h_m[l], tilt_m)
                + UNEXPLAINED_COST * (unseen as f32 + off_model)
                + hidden_last[l] * 0.5 * (c[l] - h[l] + s[l] - nosing_line_m).powi(2)
                    / nosing_variance_m2
        });
        let mut spread = [0.0f32; LANES];
        let fitted = LaneFits {
            c,
            h,
            s,
            first,
            radar_height_m,
            per_cut_off,
            robust: true,
        };
        for riser in on_first.chunk_by(|a, b| a.index == b.index) {
            let n = (riser[0].index - first) as f32;
            let (_, model_m) = fitted.riser_model(n);
            for p in riser {
                let y_m = p.height_m(first);
                for l in 0..LANES {
                    let r = y_m - model_m[l];
                    spread[l] += p.weight_x * tukey_weight(r, per_cut_off) * r * r;
                    cost[l] += UNEXPLAINED_COST * tukey_loss(r, per_cut_off);
                }
            }
        }
        std::array::from_fn(|l| {
            (state[l] != LaneState::Failed).then(|| {
                let variance = (spread[l] / (sw_last[l] - 2.0).max(1.0)).max(1e-4);
                HeightFit {
                    height_m: h[l],
                    cost: cost[l],
                    sigma_m: (variance * height_variance_factor[l]).sqrt(),
                }
            })
        })
    }
}

/// What the height fits of one choice of the first riser share.
#[derive(Debug, Clone, Copy)]
struct HeightProblem<'a> {
    /// The first riser's index on the comb.
    first: i32,
    /// The floor line, m.
    floor_m: f32,
    /// How far the inclination's error tilts the first riser, m.
    tilt_m: f32,
    /// Risers from the first to the furthest seen without a target.
    unseen: u32,
    /// The comb's targets from the first riser on.
    on_first: &'a [OnComb],
}

/// The height outliers (targets no model can explain) of a riser and the
/// risers beyond it, with that riser as the first riser (its own peak
/// taken as seen) or as a later one (reflected).
#[derive(Debug, Clone, Copy, Default)]
struct OutliersFrom {
    riser_first: u32,
    riser_later: u32,
}

/// Targets of one riser, at the heights `height_m` gives, that no model can
/// explain: the model puts one height on each riser, so only those within
/// one window of `window_m` (twice the height tolerance) can be inliers.
fn height_outliers(riser: &[OnComb], window_m: f32, height_m: impl Fn(&OnComb) -> f32) -> u32 {
    let most_in_window = riser
        .iter()
        .map(|low| {
            let low_m = height_m(low);
            riser
                .iter()
                .filter(|p| {
                    let y_m = height_m(p);
                    y_m >= low_m && y_m - low_m < window_m
                })
                .count()
        })
        .max()
        .unwrap_or(0);
    (riser.len() - most_in_window) as u32
}

/// The starts of the height fit.
const STARTS: usize = 3;

/// The height fits run side by side, as many as a vector register holds.
const LANES: usize = 4;

/// One value per height fit.
type Lanes = [f32; LANES];

/// Lanes from a function of the lane's index.
fn lanes(value: impl Fn(usize) -> f32) -> Lanes {
    std::array::from_fn(value)
}

/// A choice of the first riser in [`StaircaseFitter::best_first_riser`].
#[derive(Debug, Clone, Copy)]
struct FirstRiserChoice {
    /// The first riser's index on the comb.
    first: i32,
    /// Risers from the first to the furthest seen without a target.
    unseen: u32,
    /// Where the comb's targets from the first riser on start.
    start: usize,
    /// What the choice costs whatever its height fit: its unseen risers,
    /// the targets it leaves unexplained outright and the depth's prior.
    least_cost: f32,
    /// That and the height outliers: a lower bound of the choice's cost.
    bound: f32,
    /// Its place in the order from the nearest riser seen outwards.
    rank: u32,
}

/// Where one lane's height fit stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LaneState {
    Running,
    Converged,
    Failed,
}

/// The lanes' parameters and what their weights depend on, for one
/// iteration of the height fits.
#[derive(Debug, Clone, Copy)]
struct LaneFits {
    c: Lanes,
    h: Lanes,
    s: Lanes,
    first: i32,
    radar_height_m: f32,
    /// The reciprocal of Tukey's cut-off in height, 1/m.
    per_cut_off: f32,
    /// Tukey weights (false: the first iteration, every weight 1).
    robust: bool,
}

impl LaneFits {
    /// For riser `n` (from the first), lane by lane: o (1 where its
    /// concave corner is hidden, n·h above the radar) and the peak's
    /// height c + n·h + o·s.
    fn riser_model(&self, n: f32) -> (Lanes, Lanes) {
        let o = lanes(|l| {
            if n * self.h[l] > self.radar_height_m {
                1.0
            } else {
                0.0
            }
        });
        let model_m = lanes(|l| self.c[l] + n * self.h[l] + o[l] * self.s[l]);
        (o, model_m)
    }
}

/// The sums of the height fits' normal equations over the targets, per
/// lane, with weights w (x weight × Tukey weight), riser index n from the
/// first riser and o (1 for a hidden riser): N = Σ w·rowᵀrow and
/// b = Σ w·y·row for the rows (1, n, o); o is 0 or 1, so o² = o.
#[derive(Debug, Clone, Copy, Default)]
struct NormalSums {
    sw: Lanes,
    swn: Lanes,
    swnn: Lanes,
    swy: Lanes,
    swyn: Lanes,
    swo: Lanes,
    swno: Lanes,
    swyo: Lanes,
}

impl NormalSums {
    /// Adds the targets of one riser (they share n and o, so only their
    /// weights and heights are summed per target).
    fn add_riser(&mut self, riser: &[OnComb], fits: &LaneFits) {
        let n = (riser[0].index - fits.first) as f32;
        let (o, model_m) = fits.riser_model(n);
        let (mut sw, mut swy) = ([0.0f32; LANES], [0.0f32; LANES]);
        for p in riser {
            let y_m = p.height_m(fits.first);
            for l in 0..LANES {
                let w = if fits.robust {
                    p.weight_x * tukey_weight(y_m - model_m[l], fits.per_cut_off)
                } else {
                    p.weight_x
                };
                sw[l] += w;
                swy[l] += w * y_m;
            }
        }
        for l in 0..LANES {
            let (swn, swyn) = (sw[l] * n, swy[l] * n);
            self.sw[l] += sw[l];
            self.swn[l] += swn;
            self.swnn[l] += swn * n;
            self.swy[l] += swy[l];
            self.swyn[l] += swyn;
            self.swo[l] += sw[l] * o[l];
            self.swno[l] += swn * o[l];
            self.swyo[l] += swy[l] * o[l];
        }
    }
}

/// Symmetric 3 × 3 matrices, one per lane (the normal equations of the
/// height fits).
#[derive(Debug, Clone, Copy)]
struct Symmetric3 {
    m11: Lanes,
    m12: Lanes,
    m13: Lanes,
    m22: Lanes,
    m23: Lanes,
    m33: Lanes,
}

impl Symmetric3 {
    /// The inverses by cofactors (symmetric too) and the determinants; a
    /// lane whose determinant is 0 has no inverse.
    fn inverse(&self) -> (Symmetric3, Lanes) {
        let Self {
            m11,
            m12,
            m13,
            m22,
            m23,
            m33,
        } = *self;
        let c11 = lanes(|l| m22[l] * m33[l] - m23[l] * m23[l]);
        let c12 = lanes(|l| m13[l] * m23[l] - m33[l] * m12[l]);
        let c13 = lanes(|l| m12[l] * m23[l] - m22[l] * m13[l]);
        let determinant = lanes(|l| m11[l] * c11[l] + m12[l] * c12[l] + m13[l] * c13[l]);
        let per_determinant = lanes(|l| 1.0 / determinant[l]);
        let entry = |cofactor: Lanes| lanes(|l| cofactor[l] * per_determinant[l]);
        let inverse = Symmetric3 {
            m11: entry(c11),
            m12: entry(c12),
            m13: entry(c13),
            m22: entry(lanes(|l| m11[l] * m33[l] - m13[l] * m13[l])),
            m23: entry(lanes(|l| m13[l] * m12[l] - m23[l] * m11[l])),
            m33: entry(lanes(|l| m11[l] * m22[l] - m12[l] * m12[l])),
        };
        (inverse, determinant)
    }

    /// The products with the vectors `v`, lane by lane.
    fn times(&self, v: [Lanes; 3]) -> [Lanes; 3] {
        let rows = [
            [self.m11, self.m12, self.m13],
            [self.m12, self.m22, self.m23],
            [self.m13, self.m23, self.m33],
        ];
        rows.map(|row| lanes(|l| row[0][l] * v[0][l] + row[1][l] * v[1][l] + row[2][l] * v[2][l]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(x_m: f32, y_m: f32) -> Corner {
        Corner {
            range_m: x_m.hypot(y_m),
            elevation_rad: y_m.atan2(x_m),
            x_m,
            y_m,
            power_db: 20.0,
        }
    }

    /// A flight's peaks at blend `u` of each visible riser's span, a hidden
    /// riser's `NOSING_OFFSET_CM` below its nosing.
    fn flight(first_m: f32, depth_m: f32, height_m: f32, radar_m: f32, u: f32) -> Vec<Corner> {
        (0..5)
            .map(|k| {
                let k_f = k as f32;
                let hidden = k_f * height_m > radar_m;
                let lift = if hidden { 1.0 } else { k_f + u };
                let y = -radar_m
                    + if hidden {
                        (k_f + 1.0) * height_m - NOSING_OFFSET_CM / 100.0
                    } else {
                        lift * height_m
                    };
                corner(first_m + k_f * depth_m, y)
            })
            .collect()
    }

    #[test]
    fn the_height_is_unbiased_whatever_the_blend() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        for u in [0.1, 0.5, 0.9] {
            for height_m in [0.12, 0.17, 0.21] {
                let fit = fitter
                    .fit(&flight(1.5, 0.27, height_m, 0.44, u), 44.0)
                    .unwrap();
                assert!(
                    (fit.dimensions.height_cm - height_m * 100.0).abs() < 0.3,
                    "u {u} h {height_m}: {fit:?}"
                );
                assert!((fit.first_riser_x_m - 1.5).abs() < 0.01, "{fit:?}");
            }
        }
    }

    #[test]
    fn a_hidden_riser_s_nosing_ties_a_short_flight_to_the_floor_whatever_the_blend() {
        // Two visible risers and one whose concave corner is hidden: three
        // peaks for the three unknowns, so any pull of the priors shows.
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        for u in [0.05, 0.5, 0.95] {
            for (height_m, radar_m) in [(0.19, 0.36), (0.21, 0.40)] {
                let mut corners = flight(1.6, 0.25, height_m, radar_m, u);
                corners.truncate(3);
                let fit = fitter.fit(&corners, radar_m * 100.0).unwrap();
                assert!(
                    (fit.dimensions.height_cm - height_m * 100.0).abs() < 0.3,
                    "u {u} h {height_m}: {fit:?}"
                );
            }
        }
    }

    #[test]
    fn fitting_from_the_least_bound_up_chooses_the_cheapest_first_riser() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        let mut checked = 0;
        for _ in 0..400 {
            let radar_m = rng.random_range(0.36f32..0.50);
            let mut corners = flight(
                rng.random_range(0.8f32..2.5),
                rng.random_range(0.22f32..0.37),
                rng.random_range(0.12f32..0.22),
                radar_m,
                rng.random_range(0.0f32..1.0),
            );
            // Clutter on the floor before the stairs and anywhere else.
            for _ in 0..rng.random_range(0..5) {
                let x_m = rng.random_range(0.2f32..4.0);
                let y_m = if rng.random_bool(0.5) {
                    -radar_m + rng.random_range(-0.02f32..0.02)
                } else {
                    rng.random_range(-0.8f32..0.6)
                };
                corners.push(corner(x_m, y_m));
            }
            corners.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
            if fitter.fit(&corners, radar_m * 100.0).is_none() {
                continue;
            }
            let LastComb {
                first: chosen,
                floor_m,
                ..
            } = fitter.last_comb.unwrap();
            // Every choice fitted, none spared: the least cost (the depth's
            // prior is the same for all), ties to the nearest.
            let fits: Vec<(f32, u32, i32)> = fitter
                .choices
                .iter()
                .filter_map(|c| {
                    let on_first = &fitter.on_comb[c.start..];
                    let fit = fitter.best_height_fit(c.first, floor_m, c.unseen, on_first)?;
                    Some((fit.cost, c.rank, c.first))
                })
                .collect();
            let cheapest = fits
                .iter()
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .unwrap();
            assert_eq!(chosen, cheapest.2, "{fits:?}");
            checked += 1;
        }
        assert!(checked > 300, "{checked}");
    }

    #[test]
    fn the_first_riser_is_found_when_its_own_peak_is_missing() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        let mut corners = flight(1.2, 0.30, 0.16, 0.45, 0.5);
        corners.remove(0);
        let fit = fitter.fit(&corners, 45.0).unwrap();
        assert!((fit.first_riser_x_m - 1.2).abs() < 0.01, "{fit:?}");
        assert!((fit.dimensions.depth_cm - 30.0).abs() < 0.1, "{fit:?}");
    }

    #[test]
    fn outliers_images_and_clutter_are_harmless() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        let mut corners = flight(1.4, 0.28, 0.19, 0.46, 0.4);
        // A floor image of the second riser's peak, clutter just below the
        // radar and on the floor, and a wall return far above.
        let image_y = -2.0 * 0.46 - corners[1].y_m;
        corners.push(corner(corners[1].x_m, image_y));
        corners.push(corner(0.2, -0.4));
        corners.push(corner(0.9, -0.46));
        corners.push(corner(2.05, 0.9));
        let fit = fitter.fit(&corners, 46.0).unwrap();
        assert!((fit.dimensions.height_cm - 19.0).abs() < 0.3, "{fit:?}");
        assert!((fit.dimensions.depth_cm - 28.0).abs() < 0.2, "{fit:?}");
        assert!((fit.first_riser_x_m - 1.4).abs() < 0.01, "{fit:?}");
    }

    #[test]
    fn a_first_riser_peak_pulled_below_the_floor_line_is_not_taken_for_clutter() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        // A validation frame (risers 30.2 cm apart, 14.3 cm high, the first
        // at 1.752 m, the radar 40.1 cm up): the first riser's peak on the
        // floor line (its nosing's floor-bounce image merged in), floor
        // clutter one tread before it and just below the radar.
        let floor_m = -0.401;
        let corners = [
            corner(0.116, floor_m - 0.003),
            corner(1.746, floor_m - 0.010),
            corner(2.040, floor_m + 0.104),
            corner(2.346, floor_m + 0.275),
            corner(1.443, floor_m - 0.032),
        ];
        let fit = fitter.fit(&corners, 40.1).unwrap();
        assert!((fit.first_riser_x_m - 1.752).abs() < 0.02, "{fit:?}");
    }

    #[test]
    fn a_riser_seen_only_through_its_floor_image_is_read_as_seen() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        // Tall risers (21 cm over 25 cm, the radar 40 cm up): the third to
        // fifth risers show only their floor-bounce images, as far below
        // the floor as their peaks are above it.
        let floor_m = -0.40;
        let mut corners = flight(1.5, 0.25, 0.21, 0.40, 0.4);
        for image in &mut corners[2..] {
            *image = corner(image.x_m, 2.0 * floor_m - image.y_m);
        }
        let fit = fitter.fit(&corners, 40.0).unwrap();
        assert!((fit.dimensions.height_cm - 21.0).abs() < 0.1, "{fit:?}");
        assert!((fit.first_riser_x_m - 1.5).abs() < 0.01, "{fit:?}");
    }

    #[test]
    fn the_first_riser_peak_below_the_floor_line_is_taken_where_it_is() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        // A validation frame of a steep flight (risers 27.1 cm apart, 20.5 cm
        // high, the first at 2.281 m, the radar 42.5 cm up): the first
        // riser's peak 2 cm below the floor line (its concave corner, its
        // nosing and the nosing's floor image merged), the second riser's
        // 6 cm below its concave corner, the third's at its concave corner,
        // clutter just below the radar and a return off the comb. Reflected
        // about the floor, the first riser's peak sat higher up its span
        // than the others' and the fit read 12.3 cm.
        let corners = [
            corner(0.078, -0.427),
            corner(2.541, -0.273),
            corner(2.275, -0.445),
            corner(2.819, -0.007),
            corner(3.219, 0.352),
        ];
        let fit = fitter.fit(&corners, 42.47).unwrap();
        assert!((fit.first_riser_x_m - 2.281).abs() < 0.02, "{fit:?}");
        assert!((fit.dimensions.height_cm - 20.5).abs() < 1.0, "{fit:?}");
    }

    #[test]
    fn a_start_far_from_the_rise_does_not_decide_the_first_riser() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        // A validation frame (risers 32.8 cm apart, 14.9 cm high, the first
        // at 2.798 m, the radar 46.5 cm up, the inclination 1.1° off): the
        // first riser's peak half a rise up its span, the third riser's
        // pulled down to the second's height. Started from the middle of
        // the rise's prior alone, the fit called the second riser the
        // first. (In the frame itself the first riser's peak lay as far
        // below the floor line, its nosing's image merged in; taken as
        // seen, the floor prior makes the second riser the first there.)
        let (floor_m, rise_m) = (-0.465, 0.149);
        let corners = [
            (0.880, -0.23),
            (2.783, 0.55),
            (3.119, 0.99),
            (3.447, 1.09),
            (3.787, 3.17),
            (4.119, 3.96),
            (4.450, 4.93),
        ]
        .map(|(x_m, rises)| corner(x_m, floor_m + rises * rise_m));
        let fit = fitter.fit(&corners, 46.5).unwrap();
        assert!((fit.first_riser_x_m - 2.798).abs() < 0.03, "{fit:?}");
    }

    #[test]
    fn a_comb_with_more_gaps_than_teeth_is_no_staircase() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        // Three targets that fall on a 36.6 cm comb, with three empty teeth.
        let sparse = [corner(0.57, -0.23), corner(2.03, 0.40), corner(2.40, 0.55)];
        assert_eq!(fitter.fit(&sparse, 37.0), None);
    }

    #[test]
    fn a_refit_takes_the_first_riser_it_is_given() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        assert_eq!(fitter.refit_from_riser(1.2), None, "no fit yet");
        let corners = flight(1.2, 0.3, 0.17, 0.45, 0.5);
        let own = fitter.fit(&corners, 45.0).unwrap();
        assert_eq!(own.risers, 5);
        assert_eq!(fitter.refit_from_riser(1.21), Some(own), "its own choice");
        // One riser on: the first riser's peak is outside the model now.
        let later = fitter.refit_from_riser(1.5).unwrap();
        assert!((later.first_riser_x_m - 1.5).abs() < 0.005, "{later:?}");
        assert_eq!(later.risers, 4);
        // Beyond the last riser but one, fewer than two risers are left.
        assert_eq!(fitter.refit_from_riser(2.4), None);
        assert_eq!(fitter.fit(&[], 45.0), None);
        assert_eq!(
            fitter.refit_from_riser(1.2),
            None,
            "the last frame had no fit"
        );
    }

    #[test]
    fn the_nearest_integer_is_an_integer_at_most_half_away() {
        let mut x = -300.0f32;
        while x < 300.0 {
            let n = nearest_integer(x);
            assert_eq!(n, n.trunc(), "{x} → {n}");
            assert!((n - x).abs() <= 0.5, "{x} → {n}");
            if (x - x.trunc()).abs() != 0.5 {
                assert_eq!(n, x.round(), "{x}");
            }
            x += 0.0137;
        }
        assert_eq!(nearest_integer(4_000_000.3), 4_000_000.0);
        assert_eq!(nearest_integer(-2.5).abs(), 2.0);
        assert!(nearest_integer(f32::NAN).is_nan());
    }

    #[test]
    fn one_riser_is_no_staircase() {
        let mut fitter = StaircaseFitter::new(StaircaseConfig::default(), 32);
        assert_eq!(fitter.fit(&[], 45.0), None);
        assert_eq!(
            fitter.fit(&[corner(1.0, -0.3), corner(1.01, -0.2)], 45.0),
            None
        );
    }
}
