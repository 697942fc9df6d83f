//! A sliding window of one static quantity's per-frame values (a track's
//! depth or height) and its Huber M-estimate of location, solved exactly.
//!
//! The window is kept twice: as a ring buffer in arrival order (which value
//! leaves next) and sorted, so that the median and the median absolute
//! deviation are read off without a selection. Huber's estimate for a
//! scale s is the root of ψ-sum(μ) = Σ clamp((xᵢ − μ)/s, −k, k), a
//! continuous, decreasing, piecewise linear function of μ whose kinks are
//! the values ± k·s. On each piece the clamped counts are fixed and the
//! root of the piece's line has a closed form: Newton's method, started at
//! the median, steps from piece to piece (bracketed, so that it cannot
//! cycle) and stops exactly once a step lands on the piece it was taken
//! from, usually after one to three steps. Each step finds the clamped
//! counts by bisection of the sorted values and sums the deviations of
//! those between. An iteratively reweighted mean needs more passes over
//! the window, each with a division per value, and reaches the root only
//! to its tolerance.
//!
//! Only the ring buffer and its capacity are saved (serde); the sorted
//! values follow from them and are rebuilt when a window is read back.

use serde::{Deserialize, Serialize};

/// Huber's tuning constant (95 % efficiency at the normal distribution).
const HUBER_K: f32 = 1.345;

/// The MAD of a normal distribution times this is its σ.
const MAD_TO_SIGMA: f32 = 1.4826;

/// A robust location estimate with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct Robust {
    /// The Huber M-estimate of location.
    pub value: f32,
    /// Its standard error.
    pub sigma: f32,
    /// The scale it used: the MAD as a σ, floored.
    pub spread: f32,
}

/// The window; allocation-free after construction, and after it is read
/// back (its room is reserved then).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "SavedWindow")]
pub(crate) struct RobustWindow {
    /// The values in arrival order.
    values: Vec<f32>,
    /// Where the next value goes: the oldest once the window is full, the
    /// end until then.
    next: usize,
    /// The most values the window holds.
    capacity: usize,
    /// The same values sorted by `f32::total_cmp`.
    #[serde(skip_serializing)]
    sorted: Vec<f32>,
}

/// What a window saves: its ring buffer and capacity.
#[derive(Deserialize)]
struct SavedWindow {
    values: Vec<f32>,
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
    /// A value is not finite: no frame's estimate is.
    #[error("window value {index} is {value}, not a finite estimate")]
    NotFinite {
        /// Where in the ring buffer.
        index: usize,
        /// The value.
        value: f32,
    },
}

impl TryFrom<SavedWindow> for RobustWindow {
    type Error = SavedWindowError;

    /// The saved window, checked, with its sorted values rebuilt and its
    /// whole capacity reserved.
    fn try_from(saved: SavedWindow) -> Result<Self, Self::Error> {
        let SavedWindow {
            mut values,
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
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SavedWindowError::NotFinite { index, value });
        }
        values.reserve_exact(capacity - len);
        let mut sorted = Vec::with_capacity(capacity);
        sorted.extend_from_slice(&values);
        sorted.sort_unstable_by(f32::total_cmp);
        Ok(Self {
            values,
            next,
            capacity,
            sorted,
        })
    }
}

/// Where a location splits the window: how many values lie more than k·s
/// below it (ψ clamped at −k) and above it (+k), and the sums over those
/// within of their deviations from the window's median (small numbers,
/// so f32 sums lose nothing that shows).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    below: f32,
    above: f32,
    within: f32,
    /// Σd over the values within, d = x − median.
    sum: f32,
    /// Σd² over the values within.
    sum_sq: f32,
}

impl Split {
    /// s·ψ-sum at the offset `offset` from the median for `ks` = k·s,
    /// were the counts those of this split.
    fn psi_sum(&self, offset: f32, ks: f32) -> f32 {
        ks * (self.above - self.below) + self.sum - self.within * offset
    }

    /// The root of [`Split::psi_sum`] (NaN when no value lies within).
    fn root(&self, ks: f32) -> f32 {
        (self.sum + ks * (self.above - self.below)) / self.within
    }

    /// Whether `other` has the same clamped counts (the same piece).
    fn same_piece(&self, other: &Split) -> bool {
        self.below == other.below && self.above == other.above
    }
}

/// The lanes of a split's sums: two vector registers each, so that the
/// additions of one do not wait on those of the other.
const SPLIT_LANES: usize = 8;

/// Σ `term`(x) over `values`, in [`SPLIT_LANES`] lanes (one sum per
/// loop, so that the compiler puts the lanes side by side in vector
/// registers).
fn lanes_sum(values: &[f32], term: impl Fn(f32) -> f32) -> f32 {
    let mut lanes = [0.0f32; SPLIT_LANES];
    let chunks = values.chunks_exact(SPLIT_LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for l in 0..SPLIT_LANES {
            lanes[l] += term(chunk[l]);
        }
    }
    for (l, &value) in rest.iter().enumerate() {
        lanes[l] += term(value);
    }
    lanes.iter().sum()
}

/// A cap on the Newton steps, for safety only: the steps end within five
/// passes on every window tried (one to three on nine in ten), and
/// bisection of an f32's range would end well within.
const MAX_STEPS: usize = 80;

impl RobustWindow {
    /// An empty window of `capacity` values (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            values: Vec::with_capacity(capacity),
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

    /// Adds `value` (finite: the tracker passes no other), and once the
    /// window is full drops the oldest.
    pub fn push(&mut self, value: f32) {
        if self.values.len() < self.capacity {
            self.values.push(value);
        } else {
            let evicted = std::mem::replace(&mut self.values[self.next], value);
            self.sorted.remove(self.sorted_position(evicted));
        }
        self.sorted.insert(self.sorted_position(value), value);
        self.next = (self.next + 1) % self.capacity;
    }

    /// Where `value` goes in the sorted values: after every smaller one
    /// (by `f32::total_cmp`), before any equal one.
    fn sorted_position(&self, value: f32) -> usize {
        self.sorted.partition_point(|v| v.total_cmp(&value).is_lt())
    }

    /// The median of the window: the middle value, or for an even count
    /// the mean of the two middle ones (the lower one the largest non-NaN
    /// value of the lower half, −∞ if there is none).
    fn median(&self) -> f32 {
        let n = self.sorted.len();
        let upper = self.sorted[n / 2];
        if n % 2 == 1 {
            upper
        } else {
            let lower = self.sorted[..n / 2]
                .iter()
                .rev()
                .copied()
                .find(|v| !v.is_nan())
                .unwrap_or(f32::NEG_INFINITY);
            0.5 * (lower + upper)
        }
    }

    /// The median of |value − `median`| over the window. The deviations
    /// grow outwards from `median` on both sides of the sorted values, so
    /// they are two sorted sequences, and the middle ones are found by
    /// bisection over how many of them come from the side below.
    fn median_absolute_deviation(&self, median: f32) -> f32 {
        let n = self.sorted.len();
        let (below, above) = self.sorted.split_at(self.sorted_position(median));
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

    /// How the offset `offset` from `median` splits the window at a
    /// half-width `ks` (k·s). The deviations x − median grow with x (the
    /// subtraction's rounding keeps their order), so the values below and
    /// above are the ends of the sorted values, found by bisection, and
    /// the sums run over the values between, in eight lanes without a
    /// branch.
    fn split(&self, median: f32, offset: f32, ks: f32) -> Split {
        let (low, high) = (offset - ks, offset + ks);
        let start = self.sorted.partition_point(|&v| v - median < low);
        let end = self.sorted.partition_point(|&v| v - median <= high);
        let within = &self.sorted[start..end.max(start)];
        let sum = lanes_sum(within, |x| x - median);
        let sum_sq = lanes_sum(within, |x| (x - median) * (x - median));
        Split {
            below: start as f32,
            above: (self.sorted.len() - end.max(start)) as f32,
            within: within.len() as f32,
            sum,
            sum_sq,
        }
    }

    /// Huber's location for the scale `spread`, as an offset from
    /// `median` where Newton's method starts, and the window's split
    /// there: the root of the ψ-sum.
    fn huber_offset(&self, median: f32, spread: f32) -> (f32, Split) {
        let ks = HUBER_K * spread;
        // The ψ-sum is positive below the root and negative above.
        let (mut low, mut high) = (f32::NEG_INFINITY, f32::INFINITY);
        let mut offset = 0.0;
        let mut stepped_from: Option<Split> = None;
        for _ in 0..MAX_STEPS {
            let split = self.split(median, offset, ks);
            if stepped_from.is_some_and(|from| from.same_piece(&split)) {
                // The step stayed on the piece whose line it solved.
                return (offset, split);
            }
            let psi_sum = split.psi_sum(offset, ks);
            if psi_sum > 0.0 {
                low = offset;
            } else if psi_sum < 0.0 {
                high = offset;
            } else {
                // The root exactly (or NaN, which only values that are not
                // finite give, and no step would mend).
                return (offset, split);
            }
            let root = split.root(ks);
            if root > low && root < high {
                offset = root;
                stepped_from = Some(split);
            } else {
                // Outside the bracket (or no value within): bisect; one end
                // may still be open, then step a scale beyond the other.
                offset = match (low.is_finite(), high.is_finite()) {
                    (true, true) => 0.5 * (low + high),
                    (true, false) => low + spread,
                    _ => high - spread,
                };
                stepped_from = None;
            }
        }
        (offset, self.split(median, offset, ks))
    }

    /// Huber M-estimate with the MAD scale (floored at `min_spread`, which
    /// must be above 0: a window of equal values has no spread), and
    /// its asymptotic standard error s·√E[ψ²]/E[ψ′]/√n_eff for
    /// `correlation` frames per independent one.
    pub fn estimate(&self, min_spread: f32, correlation: f32) -> Option<Robust> {
        if self.sorted.is_empty() {
            return None;
        }
        let median = self.median();
        let spread = (MAD_TO_SIGMA * self.median_absolute_deviation(median)).max(min_spread);
        let (offset, split) = self.huber_offset(median, spread);
        let Split {
            below,
            above,
            within,
            sum,
            sum_sq,
        } = split;
        let s = f64::from(spread);
        let (offset_f64, within_f64) = (f64::from(offset), f64::from(within));
        let squared_within = (f64::from(sum_sq) - 2.0 * offset_f64 * f64::from(sum)
            + within_f64 * offset_f64 * offset_f64)
            .max(0.0)
            / (s * s);
        let huber_k = f64::from(HUBER_K);
        let psi_squared = huber_k * huber_k * f64::from(below + above) + squared_within;
        let n = self.sorted.len() as f64;
        let n_eff = (n / f64::from(correlation.max(1.0))).max(1.0);
        let sigma = if within > 0.0 {
            s * (psi_squared / n).sqrt() / (within_f64 / n) / n_eff.sqrt()
        } else {
            s
        };
        Some(Robust {
            value: median + offset,
            sigma: sigma as f32,
            spread,
        })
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

    #[test]
    fn the_sorted_window_gives_the_selected_median_and_deviation_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for capacity in [1, 2, 7, 128] {
            let mut window = RobustWindow::new(capacity);
            for frame in 0..3000 {
                window.push(some_value(&mut rng));
                let median = window.median();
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
    fn the_huber_estimate_is_the_root_of_the_psi_sum_with_its_variance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for capacity in [1, 2, 5, 128] {
            let mut window = RobustWindow::new(capacity);
            for frame in 0..2000 {
                window.push(some_value(&mut rng));
                let estimate = window.estimate(0.3, 4.0).unwrap();
                // Straight from the definitions, over the ring buffer.
                let s = f64::from(estimate.spread);
                let psi =
                    |x: f32| ((f64::from(x) - f64::from(estimate.value)) / s).clamp(-1.345, 1.345);
                let n = window.values.len() as f64;
                let psi_sum: f64 = window.values.iter().map(|&x| psi(x)).sum();
                let slope = window
                    .values
                    .iter()
                    .filter(|&&x| psi(x).abs() < 1.345)
                    .count() as f64;
                // Solved in f32 about the median: that much off the root.
                let rounding = (f64::from(estimate.value).abs() / s + 2.0) * 1e-6;
                assert!(
                    psi_sum.abs() <= slope * rounding + 1e-9,
                    "capacity {capacity} frame {frame}: ψ-sum {psi_sum} at {estimate:?}"
                );
                let psi_squared: f64 = window.values.iter().map(|&x| psi(x).powi(2)).sum();
                if slope > 0.0 {
                    let n_eff = (n / 4.0).max(1.0);
                    let sigma = s * (psi_squared / n).sqrt() / (slope / n) / n_eff.sqrt();
                    assert!(
                        (f64::from(estimate.sigma) - sigma).abs() <= 1e-4 * sigma,
                        "capacity {capacity} frame {frame}: σ {} against {sigma}",
                        estimate.sigma
                    );
                }
            }
        }
    }

    #[test]
    fn a_window_read_back_estimates_bit_for_bit_as_the_one_saved() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut window = RobustWindow::new(16);
        for _ in 0..40 {
            window.push(some_value(&mut rng));
        }
        let saved = serde_json::to_string(&window).unwrap();
        let mut read: RobustWindow = serde_json::from_str(&saved).unwrap();
        assert_eq!(read.capacity(), 16);
        for _ in 0..40 {
            assert_eq!(read.estimate(0.3, 4.0), window.estimate(0.3, 4.0));
            assert_eq!(read.newest(), window.newest());
            let value = some_value(&mut rng);
            window.push(value);
            read.push(value);
        }
        // A window still filling keeps its capacity.
        let mut filling = RobustWindow::new(16);
        for value in [3.0, 1.0, 2.0] {
            filling.push(value);
        }
        let saved = serde_json::to_string(&filling).unwrap();
        let mut read: RobustWindow = serde_json::from_str(&saved).unwrap();
        for value in 0..20 {
            assert_eq!(read.estimate(0.3, 4.0), filling.estimate(0.3, 4.0));
            read.push(value as f32);
            filling.push(value as f32);
        }
        assert_eq!(read.len(), 16);
        assert_eq!(read.values, filling.values);
        for (corrupt, why) in [
            (
                r#"{"values": [1.0, 2.0], "next": 3, "capacity": 4}"#,
                "2 values at position 3",
            ),
            (
                r#"{"values": [1.0, 2.0], "next": 0, "capacity": 4}"#,
                "2 values at position 0",
            ),
            (
                r#"{"values": [1.0, 2.0], "next": 0, "capacity": 1}"#,
                "capacity of 1",
            ),
            (
                r#"{"values": [], "next": 0, "capacity": 0}"#,
                "capacity of 0",
            ),
        ] {
            let error = serde_json::from_str::<RobustWindow>(corrupt).unwrap_err();
            assert!(error.to_string().contains(why), "{corrupt}: {error}");
        }
        // JSON has no NaN; the chain's binary state does.
        let not_finite = SavedWindow {
            values: vec![1.0, f32::NAN],
            next: 0,
            capacity: 2,
        };
        let error = RobustWindow::try_from(not_finite).unwrap_err();
        assert!(error.to_string().contains("value 1 is NaN"), "{error}");
    }
}
