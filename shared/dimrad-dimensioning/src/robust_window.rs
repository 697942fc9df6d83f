//! A sliding window of one static quantity's per-frame values (a track's
//! depth or height), each alike or with its own σ, and their (weighted)
//! Huber M-estimate of location, solved exactly.
//!
//! A frame's staircase fit knows how well it measured: a fit tied to the
//! floor by a hidden riser's nosing, or over many risers, reads the rise
//! better than one over two visible risers, and its σ says so (weighting
//! by it lowers the fused height error by about a tenth on the validation
//! split; docs/dimensioning.md). Each value xᵢ therefore counts by its
//! precision relative to the window's mean, vᵢ = (1/σᵢ) / mean(1/σ): the
//! estimate is the root of ψ-sum(μ) = Σ vᵢ·clamp(vᵢ·(xᵢ − μ)/s, −k, k),
//! Huber's ψ of the standardised residuals, with the scale s from the
//! median absolute deviation of the values. With equal σ it is the plain
//! Huber estimate. The fits' σ set only the weights, and only relative to
//! each other; the error comes from the window's own scatter, so fits
//! whose σ are all too small or all too large change nothing.
//!
//! A window's [`Weighting`] says how its values count: [`ByPrecision`]
//! keeps each value's precision beside it, [`Equal`] keeps nothing and
//! passes over the window weigh every value alike, without the work of
//! weights that are all 1.
//!
//! The window is kept twice: as ring buffers in arrival order (which value
//! leaves next, and in a weighted window each value's precision) and its
//! values sorted, so that the median and the median absolute deviation
//! are read off without a selection. The ψ-sum is continuous, decreasing and piecewise linear in
//! μ, with kinks at xᵢ ± k·s/vᵢ. Newton's method, started at the median
//! and bracketed (so that it cannot cycle), steps to the root of each
//! piece's line, and ends once a step lands on the piece it was taken
//! from (the next step is then a rounding), within two to six passes over
//! the window, each a branch-free sum in four lanes. An iteratively
//! reweighted mean needs more passes, each with a division per value, and
//! reaches the root only to its tolerance.
//!
//! Only the ring buffers and the capacity are saved (serde); the sorted
//! values follow from them and are rebuilt when a window is read back.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Huber's tuning constant (95 % efficiency at the normal distribution).
const HUBER_K: f32 = 1.345;

/// The MAD of a normal distribution times this is its σ.
const MAD_TO_SIGMA: f32 = 1.4826;

/// A robust location estimate with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct Robust {
    /// The weighted Huber M-estimate of location.
    pub value: f32,
    /// Its standard error.
    pub sigma: f32,
    /// The scale it used, for a value of the window's mean precision:
    /// the MAD as a σ, floored.
    pub spread: f32,
}

/// The lanes of a split's pass over the window: one vector register per
/// sum (SSE2, NEON), so that the additions of one lane do not wait on
/// those of another and the sums stay in registers.
const LANES: usize = 4;

/// How a window's values count against each other: what it keeps of each
/// value besides the value, and the precisions a pass over the window
/// weights by.
pub(crate) trait Weighting:
    std::fmt::Debug + Clone + Default + Serialize + DeserializeOwned
{
    /// Reserves room for `capacity` values in all.
    fn reserve(&mut self, capacity: usize);
    /// Forgets every value's weight.
    fn clear(&mut self);
    /// The mean and the least of the precisions (the window not empty).
    fn mean_and_least(&self) -> (f32, f32);
    /// The precisions of the values in groups of [`LANES`], and of the
    /// last `left` values (fewer than [`LANES`]) padded with 0.
    fn lanes(&self, left: usize) -> (impl Iterator<Item = [f32; LANES]>, [f32; LANES]);
    /// Whether the weights a window of `len` values was saved with fit
    /// it.
    fn check(&self, len: usize) -> Result<(), SavedWindowError>;
}

/// Every value counts alike: the plain Huber estimate, and nothing kept
/// beside the values.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Equal;

impl Weighting for Equal {
    fn reserve(&mut self, _: usize) {}

    fn clear(&mut self) {}

    fn mean_and_least(&self) -> (f32, f32) {
        (1.0, 1.0)
    }

    fn lanes(&self, left: usize) -> (impl Iterator<Item = [f32; LANES]>, [f32; LANES]) {
        (
            std::iter::repeat([1.0; LANES]),
            std::array::from_fn(|l| if l < left { 1.0 } else { 0.0 }),
        )
    }

    fn check(&self, _: usize) -> Result<(), SavedWindowError> {
        Ok(())
    }
}

/// Each value counts by its own precision 1/σ, relative to the window's
/// mean precision; kept in the ring buffer's order.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub(crate) struct ByPrecision(Vec<f32>);

impl Weighting for ByPrecision {
    fn reserve(&mut self, capacity: usize) {
        self.0.reserve_exact(capacity.saturating_sub(self.0.len()));
    }

    fn clear(&mut self) {
        self.0.clear();
    }

    /// In one pass of [`LANES`] lanes.
    fn mean_and_least(&self) -> (f32, f32) {
        let (mut sum, mut least) = ([0.0f32; LANES], [f32::INFINITY; LANES]);
        let (precisions, left) = self.0.as_chunks::<LANES>();
        for p in precisions {
            for l in 0..LANES {
                sum[l] += p[l];
                least[l] = if p[l] < least[l] { p[l] } else { least[l] };
            }
        }
        for (l, &p) in left.iter().enumerate() {
            sum[l] += p;
            least[l] = if p < least[l] { p } else { least[l] };
        }
        let least = least.iter().copied().fold(f32::INFINITY, f32::min);
        (total(sum) / self.0.len() as f32, least)
    }

    fn lanes(&self, _: usize) -> (impl Iterator<Item = [f32; LANES]>, [f32; LANES]) {
        let (precisions, left) = self.0.as_chunks::<LANES>();
        let mut padded = [0.0; LANES];
        padded[..left.len()].copy_from_slice(left);
        (precisions.iter().copied(), padded)
    }

    fn check(&self, len: usize) -> Result<(), SavedWindowError> {
        if self.0.len() != len {
            return Err(SavedWindowError::Precisions {
                len,
                precisions: self.0.len(),
            });
        }
        match self
            .0
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.is_finite() && **p > 0.0))
        {
            Some((index, &precision)) => Err(SavedWindowError::BadPrecision { index, precision }),
            None => Ok(()),
        }
    }
}

/// The window; allocation-free after construction, and after it is read
/// back (its room is reserved then).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "SavedWindow<W>", bound(deserialize = "W: Weighting"))]
pub(crate) struct RobustWindow<W: Weighting> {
    /// The values in arrival order.
    values: Vec<f32>,
    /// What each value counts by, in the same order.
    weights: W,
    /// Where the next value goes: the oldest once the window is full, the
    /// end until then.
    next: usize,
    /// The most values the window holds.
    capacity: usize,
    /// The same values sorted by `f32::total_cmp`.
    #[serde(skip_serializing)]
    sorted: Vec<f32>,
}

/// What a window saves: its ring buffers and capacity.
#[derive(Deserialize)]
#[serde(bound(deserialize = "W: Weighting"))]
struct SavedWindow<W> {
    values: Vec<f32>,
    weights: W,
    next: usize,
    capacity: usize,
}

/// Why a saved window cannot be read back.
#[derive(Debug, thiserror::Error)]
pub(crate) enum SavedWindowError {
    /// The values and the ring position do not fit the capacity: more
    /// values than it, or a position other than the end of a window still
    /// filling or inside a full one.
    #[error("window of {len} values at position {next} does not fit its capacity of {capacity}")]
    Shape {
        /// The saved values.
        len: usize,
        /// The saved position.
        next: usize,
        /// The saved capacity.
        capacity: usize,
    },
    /// A weighted window's precisions are not one per value.
    #[error("window of {len} values has {precisions} precisions, not one per value")]
    Precisions {
        /// The saved values.
        len: usize,
        /// The saved precisions.
        precisions: usize,
    },
    /// A value is not finite: no frame's estimate is.
    #[error("window value {index} is {value}, not a finite estimate")]
    NotFinite {
        /// Where in the ring buffer.
        index: usize,
        /// The value.
        value: f32,
    },
    /// A precision is not finite and positive: no frame's σ gives one.
    #[error("window precision {index} is {precision}, not a finite positive 1/σ")]
    BadPrecision {
        /// Where in the ring buffer.
        index: usize,
        /// The precision.
        precision: f32,
    },
}

impl<W: Weighting> TryFrom<SavedWindow<W>> for RobustWindow<W> {
    type Error = SavedWindowError;

    /// The saved window, checked, with its sorted values rebuilt and its
    /// whole capacity reserved.
    fn try_from(saved: SavedWindow<W>) -> Result<Self, Self::Error> {
        let SavedWindow {
            mut values,
            mut weights,
            next,
            capacity,
        } = saved;
        let len = values.len();
        let position_fits = if len == capacity {
            next < len
        } else {
            next == len
        };
        if capacity == 0 || len > capacity || !position_fits {
            return Err(SavedWindowError::Shape {
                len,
                next,
                capacity,
            });
        }
        weights.check(len)?;
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SavedWindowError::NotFinite { index, value });
        }
        values.reserve_exact(capacity - len);
        weights.reserve(capacity);
        let mut sorted = Vec::with_capacity(capacity);
        sorted.extend_from_slice(&values);
        sorted.sort_unstable_by(f32::total_cmp);
        Ok(Self {
            sorted,
            values,
            weights,
            next,
            capacity,
        })
    }
}

/// Where a location splits the window, for `ks` = k·s: the ψ-sum times s,
/// Σvᵢ·clamp(rᵢ, −k·s, k·s) with rᵢ = vᵢ·(xᵢ − location) the standardised
/// residual; its slope, Σv² over the values within (whose ψ is not
/// clamped); and for the variance, the sum of its terms squared.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    psi_sum: f32,
    within: f32,
    psi_squared: f32,
}

impl Split {
    /// The root of the ψ-sum's line on this split's piece, from the
    /// offset `offset` it was taken at (NaN when no value lies within).
    fn root(&self, offset: f32) -> f32 {
        offset + self.psi_sum / self.within
    }
}

/// The sum of a pass's lanes.
fn total(lanes: [f32; LANES]) -> f32 {
    lanes.iter().sum()
}

/// Where `value` goes in `sorted`: after every smaller one (by
/// `f32::total_cmp`), before any equal one.
fn sorted_position(sorted: &[f32], value: f32) -> usize {
    sorted.partition_point(|v| v.total_cmp(&value).is_lt())
}

/// The median of `sorted` (not empty): the middle value, or for an even
/// count the mean of the two middle ones (the lower one the largest
/// non-NaN value of the lower half, −∞ if there is none).
fn median_of_sorted(sorted: &[f32]) -> f32 {
    let n = sorted.len();
    let upper = sorted[n / 2];
    if n % 2 == 1 {
        upper
    } else {
        let lower = sorted[..n / 2]
            .iter()
            .rev()
            .copied()
            .find(|v| !v.is_nan())
            .unwrap_or(f32::NEG_INFINITY);
        0.5 * (lower + upper)
    }
}

/// A Newton step this small, relative to the offset and k·s, ends the
/// search: a few roundings of an f32.
const STEP_TOLERANCE: f32 = 4.0 * f32::EPSILON;

/// A cap on the Newton steps, for safety only: on the unit tests' windows
/// of ties, outliers and weights a hundredfold apart the steps end within
/// six passes (three or four on most), and bisection of an f32's range
/// would end well within.
const MAX_STEPS: usize = 80;

impl<W: Weighting> RobustWindow<W> {
    /// An empty window of `capacity` values (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        let mut weights = W::default();
        weights.reserve(capacity);
        Self {
            values: Vec::with_capacity(capacity),
            weights,
            next: 0,
            capacity,
            sorted: Vec::with_capacity(capacity),
        }
    }

    /// The most values the window holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Empties the window.
    pub fn clear(&mut self) {
        self.values.clear();
        self.weights.clear();
        self.sorted.clear();
        self.next = 0;
    }

    /// The values in the window.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// The newest value.
    pub fn newest(&self) -> Option<f32> {
        let len = self.values.len();
        (len > 0).then(|| self.values[(self.next + len - 1) % len])
    }

    /// Adds `value` (finite: the tracker passes no other) in the ring
    /// buffer's next slot and to the sorted values, and once the window
    /// is full drops the oldest; the slot it took, or `None` if the
    /// window was still filling and the value went to the end.
    fn place(&mut self, value: f32) -> Option<usize> {
        let slot = self.next;
        self.next = (self.next + 1) % self.capacity;
        let replaced = if self.values.len() < self.capacity {
            self.values.push(value);
            None
        } else {
            let evicted = std::mem::replace(&mut self.values[slot], value);
            self.sorted.remove(sorted_position(&self.sorted, evicted));
            Some(slot)
        };
        self.sorted
            .insert(sorted_position(&self.sorted, value), value);
        replaced
    }

    /// The median of |value − `median`| over the window. The deviations
    /// grow outwards from `median` on both sides of the sorted values, so
    /// they are two sorted sequences, and the middle ones are found by
    /// bisection over how many of them come from the side below.
    fn median_absolute_deviation(&self, median: f32) -> f32 {
        let n = self.sorted.len();
        let (below, above) = self.sorted.split_at(sorted_position(&self.sorted, median));
        let deviations = SortedDeviations {
            below,
            above,
            median,
        };
        let upper = deviations.smallest(n / 2 + 1);
        if n % 2 == 1 {
            upper
        } else {
            0.5 * (deviations.smallest(n / 2) + upper)
        }
    }

    /// One pass over the values x and their relative precisions v (the
    /// precisions times `per_precision`), [`LANES`] at a time: `terms`
    /// gives `K` terms per lane, and each term adds to its own sum per
    /// lane (so that the compiler keeps a sum in a vector register).
    /// The last, partial group is padded with v = 0, which adds nothing
    /// to a sum weighted by v.
    fn pass<const K: usize>(
        &self,
        per_precision: f32,
        terms: impl Fn(&[f32; LANES], &[f32; LANES]) -> [[f32; LANES]; K],
    ) -> [f32; K] {
        #[inline(always)]
        fn add<const K: usize>(sums: &mut [[f32; LANES]; K], terms: [[f32; LANES]; K]) {
            for (sum, term) in sums.iter_mut().zip(terms) {
                for l in 0..LANES {
                    sum[l] += term[l];
                }
            }
        }
        let mut sums = [[0.0f32; LANES]; K];
        let relative = |p: [f32; LANES]| p.map(|p| p * per_precision);
        let (values, values_left) = self.values.as_chunks::<LANES>();
        let (precisions, precisions_left) = self.weights.lanes(values_left.len());
        for (x, p) in values.iter().zip(precisions) {
            add(&mut sums, terms(x, &relative(p)));
        }
        if !values_left.is_empty() {
            let mut x = [values_left[0]; LANES];
            x[..values_left.len()].copy_from_slice(values_left);
            add(&mut sums, terms(&x, &relative(precisions_left)));
        }
        sums.map(total)
    }

    /// How the location `median + offset` splits the window at a
    /// half-width `ks` (k·s) of the standardised residuals.
    fn split(&self, median: f32, offset: f32, ks: f32, per_precision: f32) -> Split {
        let [psi_sum, within, psi_squared] = self.pass(per_precision, |x, v| {
            let r: [f32; LANES] = std::array::from_fn(|l| v[l] * (x[l] - median - offset));
            // clamp(r, −k·s, k·s) as two choices, which vectorise; f32's
            // min and max, which must pass NaN over, do not.
            let psi: [f32; LANES] = std::array::from_fn(|l| {
                let upper = if r[l] > ks { ks } else { r[l] };
                v[l] * if upper < -ks { -ks } else { upper }
            });
            [
                psi,
                std::array::from_fn(|l| if r[l].abs() <= ks { v[l] * v[l] } else { 0.0 }),
                psi.map(|psi| psi * psi),
            ]
        });
        Split {
            psi_sum,
            within,
            psi_squared,
        }
    }

    /// Huber's location for the scale `spread`, as an offset from
    /// `median` where Newton's method starts, and the window's split
    /// there: the root of the ψ-sum.
    fn huber_offset(
        &self,
        median: f32,
        spread: f32,
        per_precision: f32,
        least_precision: f32,
    ) -> (f32, Split) {
        let ks = HUBER_K * spread;
        // The ψ-sum is positive below the root and negative above: below
        // every xᵢ − k·s/vᵢ each value's ψ is +k, above every xᵢ + k·s/vᵢ
        // it is −k. A precise value far from the rest can hold the root
        // far from the median.
        let reach = ks / (least_precision * per_precision);
        let n = self.sorted.len();
        let mut low = self.sorted[0] - median - reach;
        let mut high = self.sorted[n - 1] - median + reach;
        let mut offset = 0.0;
        for _ in 0..MAX_STEPS {
            let split = self.split(median, offset, ks, per_precision);
            if split.psi_sum > 0.0 {
                low = offset;
            } else if split.psi_sum < 0.0 {
                high = offset;
            } else {
                // The root exactly (or NaN, which only values that are not
                // finite give, and no step would mend).
                return (offset, split);
            }
            let root = split.root(offset);
            if (root - offset).abs() <= STEP_TOLERANCE * (offset.abs() + ks) {
                // On the piece whose line the last step solved: the root,
                // to the rounding of an f32.
                return (offset, split);
            }
            offset = if root > low && root < high {
                root
            } else {
                // Outside the bracket (or no value within): bisect.
                0.5 * (low + high)
            };
        }
        (offset, self.split(median, offset, ks, per_precision))
    }

    /// The weighted Huber M-estimate with the MAD scale (floored at
    /// `min_spread`, which must be above 0: a window of equal values has
    /// no spread), and its asymptotic (sandwich) standard error
    /// s·√(Σv²ψ²)/Σ′v² · √correlation (Σ′ over the values whose ψ is not
    /// clamped) for `correlation` frames per independent one.
    pub fn estimate(&self, min_spread: f32, correlation: f32) -> Option<Robust> {
        if self.sorted.is_empty() {
            return None;
        }
        let (mean_precision, least_precision) = self.weights.mean_and_least();
        let per_precision = 1.0 / mean_precision;
        let median = median_of_sorted(&self.sorted);
        let spread = (MAD_TO_SIGMA * self.median_absolute_deviation(median)).max(min_spread);
        let (offset, split) = self.huber_offset(median, spread, per_precision, least_precision);
        let n = self.sorted.len() as f32;
        let n_eff = (n / correlation.max(1.0)).max(1.0);
        let sigma = if split.within > 0.0 {
            split.psi_squared.sqrt() / split.within * (n / n_eff).sqrt()
        } else {
            spread
        };
        Some(Robust {
            value: median + offset,
            sigma,
            spread,
        })
    }
}

impl RobustWindow<Equal> {
    /// Adds `value` (finite: the tracker passes no other), and once the
    /// window is full drops the oldest.
    pub fn push(&mut self, value: f32) {
        self.place(value);
    }
}

impl RobustWindow<ByPrecision> {
    /// Adds `value` with its σ `sigma` (both finite, σ above 0: the
    /// tracker passes no other), and once the window is full drops the
    /// oldest.
    pub fn push(&mut self, value: f32, sigma: f32) {
        let precision = 1.0 / sigma;
        match self.place(value) {
            Some(slot) => self.weights.0[slot] = precision,
            None => self.weights.0.push(precision),
        }
    }
}

/// The deviations |x − median| of a sorted window, as the two increasing
/// sequences they form: the values below the median read downwards, and
/// those from it upwards.
struct SortedDeviations<'a> {
    below: &'a [f32],
    above: &'a [f32],
    median: f32,
}

impl SortedDeviations<'_> {
    /// The `i`-th smallest deviation of the side below (from 0).
    fn below(&self, i: usize) -> f32 {
        (self.below[self.below.len() - 1 - i] - self.median).abs()
    }

    /// The `j`-th smallest deviation of the side above (from 0).
    fn above(&self, j: usize) -> f32 {
        (self.above[j] - self.median).abs()
    }

    /// The `k`-th smallest deviation (from 1; k at most the window's
    /// length, at least 1), by `f32::total_cmp`: the k smallest are the i
    /// smallest below and the k − i smallest above, for the one i at which
    /// neither side's next deviation is smaller than the other side's
    /// last; the k-th is the larger of those two last ones.
    fn smallest(&self, k: usize) -> f32 {
        let (na, nb) = (self.below.len(), self.above.len());
        // i taken from below lies in lo..=hi.
        let (mut lo, mut hi) = (k.saturating_sub(nb), k.min(na));
        while lo < hi {
            let i = lo + (hi - lo) / 2;
            // Too few from below if the next one below is smaller than the
            // last one above taken.
            if self.below(i).total_cmp(&self.above(k - i - 1)).is_lt() {
                lo = i + 1;
            } else {
                hi = i;
            }
        }
        let i = lo;
        let last_below = i.checked_sub(1).map(|i| self.below(i));
        let last_above = (k - i).checked_sub(1).map(|j| self.above(j));
        match (last_below, last_above) {
            (Some(a), Some(b)) => a.max(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => f32::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The median as a selection over an unsorted copy computes it.
    fn selected_median(values: &[f32]) -> f32 {
        let mut values = values.to_vec();
        let n = values.len();
        let (_, upper, _) = values.select_nth_unstable_by(n / 2, f32::total_cmp);
        let upper = *upper;
        if n % 2 == 1 {
            upper
        } else {
            let lower = values[..n / 2]
                .iter()
                .copied()
                .fold(f32::NEG_INFINITY, f32::max);
            0.5 * (lower + upper)
        }
    }

    /// Ties, signed zeros, outliers and spread values alike.
    fn some_value(rng: &mut impl Rng) -> f32 {
        match rng.random_range(0..5) {
            0 => rng.random_range(-3..=3) as f32 * 0.5,
            1 => -0.0,
            2 => rng.random_range(-200.0f32..200.0),
            _ => rng.random_range(10.0f32..40.0),
        }
    }

    /// A fit's σ: from a tenth of the scatter to ten times it.
    fn some_sigma(rng: &mut impl Rng) -> f32 {
        10f32.powf(rng.random_range(-1.0f32..1.0))
    }

    #[test]
    fn the_sorted_window_gives_the_selected_median_and_deviation_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for capacity in [1, 2, 7, 128] {
            let mut window = RobustWindow::<ByPrecision>::new(capacity);
            for frame in 0..3000 {
                window.push(some_value(&mut rng), some_sigma(&mut rng));
                let median = median_of_sorted(&window.sorted);
                assert_eq!(
                    median.to_bits(),
                    selected_median(&window.values).to_bits(),
                    "capacity {capacity} frame {frame}"
                );
                let deviations: Vec<f32> =
                    window.values.iter().map(|v| (v - median).abs()).collect();
                assert_eq!(
                    window.median_absolute_deviation(median).to_bits(),
                    selected_median(&deviations).to_bits(),
                    "capacity {capacity} frame {frame}"
                );
            }
        }
    }

    #[test]
    fn the_estimate_is_the_root_of_the_weighted_psi_sum_with_its_variance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for capacity in [1, 2, 5, 128] {
            let mut window = RobustWindow::<ByPrecision>::new(capacity);
            for frame in 0..2000 {
                window.push(some_value(&mut rng), some_sigma(&mut rng));
                let estimate = window.estimate(0.3, 4.0).unwrap();
                // Straight from the definitions, over the ring buffer.
                let mean_precision = window.weights.0.iter().map(|&p| f64::from(p)).sum::<f64>()
                    / window.weights.0.len() as f64;
                let s = f64::from(estimate.spread);
                let terms: Vec<(f64, f64)> = window
                    .values
                    .iter()
                    .zip(&window.weights.0)
                    .map(|(&x, &p)| {
                        let v = f64::from(p) / mean_precision;
                        let r = v * (f64::from(x) - f64::from(estimate.value)) / s;
                        (v, r.clamp(-1.345, 1.345))
                    })
                    .collect();
                let psi_sum: f64 = terms.iter().map(|(v, psi)| v * psi).sum();
                let slope: f64 = terms
                    .iter()
                    .filter(|(_, psi)| psi.abs() < 1.345)
                    .map(|(v, _)| v * v)
                    .sum();
                // Solved in f32 about the median: that much off the root.
                let rounding = (f64::from(estimate.value).abs() / s + 2.0) * 1e-5;
                assert!(
                    psi_sum.abs() <= slope * rounding + 1e-6,
                    "capacity {capacity} frame {frame}: ψ-sum {psi_sum} at {estimate:?}"
                );
                if slope > 0.0 {
                    let psi_squared: f64 = terms.iter().map(|(v, psi)| (v * psi).powi(2)).sum();
                    let n = terms.len() as f64;
                    let n_eff = (n / 4.0).max(1.0);
                    let sigma = s * psi_squared.sqrt() / slope * (n / n_eff).sqrt();
                    // The residuals are f32 differences at the values' scale.
                    let tolerance = 1e-3 * sigma + 1e-5 * (f64::from(estimate.value).abs() + s);
                    assert!(
                        (f64::from(estimate.sigma) - sigma).abs() <= tolerance,
                        "capacity {capacity} frame {frame}: σ {} against {sigma}",
                        estimate.sigma
                    );
                }
            }
        }
    }

    #[test]
    fn with_equal_sigmas_it_is_the_plain_huber_estimate_whatever_their_size() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let values: Vec<f32> = (0..100).map(|_| some_value(&mut rng)).collect();
        let mut unit = RobustWindow::<ByPrecision>::new(64);
        let mut tenth = RobustWindow::<ByPrecision>::new(64);
        let mut equal = RobustWindow::<Equal>::new(64);
        for &value in &values {
            unit.push(value, 1.0);
            tenth.push(value, 0.1);
            equal.push(value);
            // An equal window weighs as unit precisions do, to the bit.
            assert_eq!(equal.estimate(0.3, 4.0), unit.estimate(0.3, 4.0));
        }
        let (a, b) = (
            unit.estimate(0.3, 4.0).unwrap(),
            tenth.estimate(0.3, 4.0).unwrap(),
        );
        assert!((a.value - b.value).abs() < 1e-4 && (a.sigma - b.sigma).abs() < 1e-4);
        // The plain Huber estimate's ψ-sum vanishes there, over the window.
        let psi_sum: f32 = values[values.len() - 64..]
            .iter()
            .map(|&x| ((x - a.value) / a.spread).clamp(-1.345, 1.345))
            .sum();
        assert!(psi_sum.abs() < 1e-3, "{psi_sum}");
        // An equal window saves its values alone, and reads back whole.
        let saved = serde_json::to_string(&equal).unwrap();
        assert!(!saved.contains("precision"), "{saved}");
        let mut read: RobustWindow<Equal> = serde_json::from_str(&saved).unwrap();
        for &value in &values[..10] {
            assert_eq!(read.estimate(0.3, 4.0), equal.estimate(0.3, 4.0));
            read.push(value);
            equal.push(value);
        }
        assert_eq!(read.values, equal.values);
    }

    #[test]
    fn precise_values_outweigh_imprecise_ones_and_an_outlier_s_pull_is_bounded() {
        // Twenty fits at 17 cm with σ 0.5 and twenty at 19 cm with σ 2:
        // the estimate lies near the precise ones.
        let mut window = RobustWindow::<ByPrecision>::new(128);
        for _ in 0..20 {
            window.push(17.0, 0.5);
            window.push(19.0, 2.0);
        }
        let estimate = window.estimate(0.3, 1.0).unwrap();
        assert!(estimate.value < 17.5, "{estimate:?}");
        // An outlier's pull does not grow with its distance.
        let mut near = window.clone();
        near.push(40.0, 0.5);
        window.push(400.0, 0.5);
        let (near, far) = (
            near.estimate(0.3, 1.0).unwrap(),
            window.estimate(0.3, 1.0).unwrap(),
        );
        assert!((near.value - far.value).abs() < 1e-4, "{near:?} {far:?}");
        assert!((far.value - estimate.value).abs() < 0.5, "{far:?}");
    }

    #[test]
    fn a_window_read_back_estimates_bit_for_bit_as_the_one_saved() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut window = RobustWindow::<ByPrecision>::new(16);
        for _ in 0..40 {
            window.push(some_value(&mut rng), some_sigma(&mut rng));
        }
        let saved = serde_json::to_string(&window).unwrap();
        let mut read: RobustWindow<ByPrecision> = serde_json::from_str(&saved).unwrap();
        assert_eq!(read.capacity(), 16);
        for _ in 0..40 {
            assert_eq!(read.estimate(0.3, 4.0), window.estimate(0.3, 4.0));
            assert_eq!(read.newest(), window.newest());
            let (value, sigma) = (some_value(&mut rng), some_sigma(&mut rng));
            window.push(value, sigma);
            read.push(value, sigma);
        }
        // A window still filling keeps its capacity.
        let mut filling = RobustWindow::<ByPrecision>::new(16);
        for value in [3.0, 1.0, 2.0] {
            filling.push(value, 1.0);
        }
        let saved = serde_json::to_string(&filling).unwrap();
        let mut read: RobustWindow<ByPrecision> = serde_json::from_str(&saved).unwrap();
        for value in 0..20 {
            assert_eq!(read.estimate(0.3, 4.0), filling.estimate(0.3, 4.0));
            read.push(value as f32, 0.5);
            filling.push(value as f32, 0.5);
        }
        assert_eq!(read.len(), 16);
        assert_eq!(read.values, filling.values);
        assert_eq!(read.weights.0, filling.weights.0);
        for (corrupt, why) in [
            (
                r#"{"values": [1.0, 2.0], "weights": [1.0, 1.0], "next": 3, "capacity": 4}"#,
                "2 values at position 3",
            ),
            (
                r#"{"values": [1.0, 2.0], "weights": [1.0, 1.0], "next": 0, "capacity": 4}"#,
                "at position 0",
            ),
            (
                r#"{"values": [1.0, 2.0], "weights": [1.0], "next": 2, "capacity": 4}"#,
                "2 values has 1 precisions",
            ),
            (
                r#"{"values": [1.0, 2.0], "weights": [1.0, 1.0], "next": 0, "capacity": 1}"#,
                "capacity of 1",
            ),
            (
                r#"{"values": [], "weights": [], "next": 0, "capacity": 0}"#,
                "capacity of 0",
            ),
            (
                r#"{"values": [1.0], "weights": [0.0], "next": 1, "capacity": 2}"#,
                "precision 0 is 0",
            ),
        ] {
            let error = serde_json::from_str::<RobustWindow<ByPrecision>>(corrupt).unwrap_err();
            assert!(error.to_string().contains(why), "{corrupt}: {error}");
        }
        // JSON has no NaN; the chain's binary state does.
        let not_finite = SavedWindow {
            values: vec![1.0, f32::NAN],
            weights: ByPrecision(vec![1.0, 1.0]),
            next: 0,
            capacity: 2,
        };
        let error = RobustWindow::try_from(not_finite).unwrap_err();
        assert!(error.to_string().contains("value 1 is NaN"), "{error}");
    }
}
