//! Constant-false-alarm-rate detection on a power profile: cell averaging
//! (CA) or ordered statistic (OS), with guard and training cells on both
//! sides of the cell under test.
//!
//! A cell is detected when its power exceeds α times the noise estimate of
//! its training cells, α = 10^(threshold_db / 10). For CA-CFAR on a profile
//! that is the non-coherent sum of K independent complex Gaussian looks
//! (K = the virtual channels here), with N training cells in the average, the
//! false-alarm probability per cell is, with β = α / N,
//!
//! Pfa = Σ_{k=0}^{K−1} C(NK + k − 1, k) · β^k / (1 + β)^(NK + k),
//!
//! which for one look is the textbook (1 + α/N)^(−N). For OS-CFAR with the
//! j-th smallest of the N cells as the estimate Y,
//! Pfa = ∫ f_j(y) · Q_K(α·y) dy, with f_j the density of the j-th order
//! statistic of N Gamma(K) cells and Q_K(x) = e^(−x) Σ_{i<K} x^i / i! (for
//! one look, Π_{i=0}^{j−1} (N − i) / (N − i + α)).
//! [`false_alarm_probability`] evaluates both. They assume independent
//! cells; the zero-padded range FFT correlates neighbouring cells, which
//! changes the measured rate somewhat (see `docs/dsp.md`).
//!
//! ```
//! use dimrad_dsp::cfar::{Cfar, CfarConfig, CfarKind};
//!
//! let mut cfar = Cfar::new(CfarConfig {
//!     kind: CfarKind::CellAveraging,
//!     guard_cells: 1,
//!     training_cells: 4,
//!     threshold_db: 10.0,
//!     os_rank: 0.75,
//! }, 32)?;
//! let mut profile = [1.0f32; 32];
//! profile[16] = 20.0;
//! cfar.prepare(&profile);
//! assert_eq!(cfar.detect(&profile, 16), Some(1.0)); // detected, noise 1.0
//! assert_eq!(cfar.detect(&profile, 10), None);
//! # Ok::<(), dimrad_dsp::cfar::CfarConfigError>(())
//! ```

use dimrad_core::settings::{check_range, InvalidSetting};
use serde::Deserialize;
use thiserror::Error;

/// How the noise level is estimated from the training cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CfarKind {
    /// The mean of the training cells: optimal in homogeneous noise, but a
    /// second target in the training cells raises it and can mask the first.
    CellAveraging,
    /// The [`CfarConfig::os_rank`] quantile of the training cells: robust
    /// while fewer than (1 − rank) of the training cells hold other targets.
    #[default]
    OrderedStatistic,
}

/// Parameters of a CFAR detector.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CfarConfig {
    /// Noise estimator. Default: ordered statistic, because stair corners
    /// come in pairs a few range bins apart and the mean of cell averaging
    /// would let one corner mask the other.
    pub kind: CfarKind,
    /// Cells skipped on each side of the cell under test, so that the
    /// target's own main lobe does not raise the noise estimate. Default 2:
    /// the training cells then end 10 bins (≈ 23 cm) away, short of most
    /// neighbouring stair corners, which would otherwise raise the noise
    /// estimate; the OS estimate tolerates the main lobe's shoulder at ±3
    /// (docs/dsp.md: coverage 34 → 45 % on the validation split).
    pub guard_cells: usize,
    /// Training cells on each side beyond the guard cells. Default 8 (16 in
    /// all; fewer at the ends of the profile, where one side is cut off).
    pub training_cells: usize,
    /// Detection threshold over the noise estimate, dB. Default 8 dB: with
    /// 16 training cells, rank 0.75 and 8 looks, a design false-alarm
    /// probability of 4e-13 per cell in white noise
    /// ([`false_alarm_probability`]), leaving margin for clutter and
    /// sidelobes.
    pub threshold_db: f32,
    /// OS-CFAR only: the quantile of the sorted training cells used as the
    /// noise estimate, in 0..=1. Default 0.75.
    pub os_rank: f32,
}

impl Default for CfarConfig {
    fn default() -> Self {
        Self {
            kind: CfarKind::OrderedStatistic,
            guard_cells: 2,
            training_cells: 8,
            threshold_db: 8.0,
            os_rank: 0.75,
        }
    }
}

/// Most guard cells on each side.
pub const MAX_GUARD_CELLS: usize = 64;
/// Most training cells on each side.
pub const MAX_TRAINING_CELLS: usize = 256;

impl CfarConfig {
    /// Checks every key's range; the error names the key.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("guard_cells", self.guard_cells, 0, MAX_GUARD_CELLS)?;
        check_range("training_cells", self.training_cells, 1, MAX_TRAINING_CELLS)?;
        check_range("threshold_db", self.threshold_db, -100.0, 100.0)?;
        check_range("os_rank", self.os_rank, 0.0, 1.0)
    }
}

/// Why [`Cfar::new`] rejected a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum CfarConfigError {
    /// No training cells: there is nothing to estimate the noise from.
    #[error("CFAR training cells is 0, expected at least 1 per side")]
    NoTrainingCells,
    /// The threshold is not a finite number.
    #[error("CFAR threshold is {threshold_db} dB, expected a finite number")]
    ThresholdNotFinite {
        /// The rejected value.
        threshold_db: f32,
    },
    /// The OS rank is outside 0..=1.
    #[error("OS-CFAR rank is {os_rank}, expected a fraction in 0..=1")]
    RankOutOfRange {
        /// The rejected value.
        os_rank: f32,
    },
}

/// A CFAR detector for profiles of one length, with its scratch memory.
#[derive(Debug, Clone)]
pub struct Cfar {
    config: CfarConfig,
    threshold_ratio: f32,
    /// CA: prefix sums of the prepared profile (length + 1 entries).
    prefix: Box<[f64]>,
    /// OS: the training cells of the cell under test.
    sorted: Box<[f32]>,
    /// OS: the estimate's index among all 2 × training cells.
    full_rank: usize,
}

impl Cfar {
    /// A detector for profiles of `profile_len` cells (allocates; start-up).
    pub fn new(config: CfarConfig, profile_len: usize) -> Result<Self, CfarConfigError> {
        if config.training_cells == 0 {
            return Err(CfarConfigError::NoTrainingCells);
        }
        if !config.threshold_db.is_finite() {
            return Err(CfarConfigError::ThresholdNotFinite {
                threshold_db: config.threshold_db,
            });
        }
        if !(0.0..=1.0).contains(&config.os_rank) {
            return Err(CfarConfigError::RankOutOfRange {
                os_rank: config.os_rank,
            });
        }
        Ok(Self {
            config,
            threshold_ratio: 10f32.powf(config.threshold_db / 10.0),
            prefix: vec![0.0; profile_len + 1].into_boxed_slice(),
            sorted: vec![0.0; 2 * config.training_cells].into_boxed_slice(),
            full_rank: os_rank_index(config.os_rank, 2 * config.training_cells),
        })
    }

    /// The configuration this detector was built with.
    pub fn config(&self) -> &CfarConfig {
        &self.config
    }

    /// Readies the detector for `profile` (for CA: its prefix sums, so each
    /// cell then costs O(1)). Call once per profile before [`Cfar::detect`].
    ///
    /// # Panics
    /// If `profile` is longer than the length the detector was built for.
    pub fn prepare(&mut self, profile: &[f32]) {
        assert!(
            profile.len() < self.prefix.len(),
            "profile of {} cells, detector built for {}",
            profile.len(),
            self.prefix.len() - 1
        );
        if self.config.kind == CfarKind::CellAveraging {
            let mut sum = 0.0;
            for (i, &power) in profile.iter().enumerate() {
                self.prefix[i] = sum;
                sum += f64::from(power);
            }
            self.prefix[profile.len()] = sum;
        }
    }

    /// Tests cell `cell` of the profile last given to [`Cfar::prepare`]:
    /// the noise estimate of its training cells if the cell exceeds the
    /// threshold over it, `None` if it does not (or has no training cell
    /// inside the profile).
    pub fn detect(&mut self, profile: &[f32], cell: usize) -> Option<f32> {
        let reach = self.config.guard_cells + self.config.training_cells;
        let left = cell.saturating_sub(reach)..cell.saturating_sub(self.config.guard_cells);
        let right = (cell + self.config.guard_cells + 1).min(profile.len())
            ..(cell + reach + 1).min(profile.len());
        let count = left.len() + right.len();
        if count == 0 {
            return None;
        }
        let power = profile[cell];
        match self.config.kind {
            CfarKind::CellAveraging => {
                let sum = self.prefix[left.end] - self.prefix[left.start] + self.prefix[right.end]
                    - self.prefix[right.start];
                let noise = (sum / count as f64) as f32;
                (power > self.threshold_ratio * noise).then_some(noise)
            }
            CfarKind::OrderedStatistic => {
                // power > α · (rank+1)-th smallest  ⇔  at least rank + 1
                // cells lie below power / α: decided without sorting, so
                // only detected cells pay for the selection.
                let rank = if count == self.sorted.len() {
                    self.full_rank
                } else {
                    os_rank_index(self.config.os_rank, count)
                };
                let limit = power / self.threshold_ratio;
                let training = || profile[left.clone()].iter().chain(&profile[right.clone()]);
                let below = training().filter(|&&cell_power| cell_power < limit).count();
                if below <= rank {
                    return None;
                }
                let cells = &mut self.sorted[..count];
                for (slot, &cell_power) in cells.iter_mut().zip(training()) {
                    *slot = cell_power;
                }
                Some(*cells.select_nth_unstable_by(rank, f32::total_cmp).1)
            }
        }
    }
}

/// The design false-alarm probability per cell of `config` with
/// `training_cells` cells in the estimate (2 × `config.training_cells` away
/// from the profile's ends), each cell the power sum of `looks` independent
/// complex Gaussian noise samples (formulas in the module documentation).
pub fn false_alarm_probability(config: &CfarConfig, training_cells: usize, looks: usize) -> f64 {
    let alpha = 10f64.powf(f64::from(config.threshold_db) / 10.0);
    match config.kind {
        CfarKind::CellAveraging => ca_false_alarm_probability(alpha, training_cells, looks),
        CfarKind::OrderedStatistic => {
            let rank = os_rank_index(config.os_rank, training_cells);
            os_false_alarm_probability(alpha, training_cells, rank + 1, looks)
        }
    }
}

/// The 0-based index of the OS estimate among `count` sorted cells.
fn os_rank_index(os_rank: f32, count: usize) -> usize {
    (os_rank * (count - 1) as f32).round() as usize
}

/// e^(−x) Σ_{i<K} x^i / i!: P(Gamma(K, 1) > x).
fn gamma_survival(looks: usize, x: f64) -> f64 {
    let mut term = 1.0;
    let mut sum = 1.0;
    for i in 1..looks {
        term *= x / i as f64;
        sum += term;
    }
    (-x).exp() * sum
}

fn ln_factorial(n: usize) -> f64 {
    (2..=n).map(|i| (i as f64).ln()).sum()
}

/// OS-CFAR: ∫ f_j(y) Q_K(α y) dy by Simpson's rule.
fn os_false_alarm_probability(alpha: f64, cells: usize, j: usize, looks: usize) -> f64 {
    let k = looks as f64;
    let ln_coefficient = ln_factorial(cells)
        - ln_factorial(j - 1)
        - ln_factorial(cells - j)
        - ln_factorial(looks - 1);
    let density = |y: f64| {
        if y <= 0.0 {
            return 0.0;
        }
        let survival = gamma_survival(looks, y);
        let cdf = (1.0 - survival).max(0.0);
        let ln_f = ln_coefficient
            + (j - 1) as f64 * cdf.ln()
            + (cells - j) as f64 * survival.ln()
            + (k - 1.0) * y.ln()
            - y;
        ln_f.exp() * gamma_survival(looks, alpha * y)
    };
    let upper = k + 12.0 * k.sqrt() + 40.0;
    let steps = 20_000;
    let h = upper / steps as f64;
    let interior: f64 = (1..steps)
        .map(|i| density(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (density(0.0) + interior + density(upper)) * h / 3.0
}

/// CA-CFAR: the negative-binomial sum of the module documentation.
fn ca_false_alarm_probability(alpha: f64, training_cells: usize, looks: usize) -> f64 {
    let n = training_cells as f64;
    let beta = alpha / n;
    let nk = n * looks as f64;
    // log C(NK + k − 1, k), built up term by term.
    let mut log_binomial = 0.0;
    (0..looks)
        .map(|k| {
            if k > 0 {
                let k = k as f64;
                log_binomial += ((nk + k - 1.0) / k).ln();
            }
            let k = k as f64;
            (log_binomial + k * beta.ln() - (nk + k) * beta.ln_1p()).exp()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn config(kind: CfarKind, threshold_db: f32) -> CfarConfig {
        CfarConfig {
            kind,
            threshold_db,
            ..CfarConfig::default()
        }
    }

    #[test]
    fn one_look_reduces_to_the_textbook_formulas() {
        let ca = false_alarm_probability(&config(CfarKind::CellAveraging, 10.0), 16, 1);
        assert!((ca - (1.0f64 + 10.0 / 16.0).powi(-16)).abs() < 1e-12);
        // OS, j = 12 of 16: Π_{i<12} (16 − i) / (16 − i + 10).
        let os = false_alarm_probability(&config(CfarKind::OrderedStatistic, 10.0), 16, 1);
        let closed: f64 = (0..12)
            .map(|i| (16.0 - i as f64) / (26.0 - i as f64))
            .product();
        assert!((os / closed - 1.0).abs() < 1e-6, "{os} vs {closed}");
    }

    /// i.i.d. noise cells, each the power sum of `looks` unit complex
    /// Gaussian samples: exponential variates summed.
    fn gamma_profile(rng: &mut ChaCha8Rng, len: usize, looks: usize) -> Vec<f32> {
        (0..len)
            .map(|_| {
                (0..looks)
                    .map(|_| -(1.0 - rng.random::<f64>()).ln())
                    .sum::<f64>() as f32
            })
            .collect()
    }

    /// The measured false-alarm rates on independent 8-look cells match the
    /// formulas within 4 binomial standard deviations.
    #[test]
    fn ca_cfar_false_alarm_rate_matches_the_formula() {
        measured_rate_matches_the_formula(config(CfarKind::CellAveraging, 3.0));
    }

    #[test]
    fn os_cfar_false_alarm_rate_matches_the_formula() {
        measured_rate_matches_the_formula(config(CfarKind::OrderedStatistic, 2.5));
    }

    fn measured_rate_matches_the_formula(config: CfarConfig) {
        let looks = 8;
        let expected = false_alarm_probability(&config, 16, looks);
        assert!(
            expected > 1e-3,
            "{config:?}: Pfa {expected} too small to measure"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let len = 256;
        let mut cfar = Cfar::new(config, len).unwrap();
        let (mut tested, mut hits) = (0u64, 0u64);
        for _ in 0..200 {
            let profile = gamma_profile(&mut rng, len, looks);
            cfar.prepare(&profile);
            // Interior cells only: the formula assumes 16 training cells.
            for cell in 12..len - 12 {
                tested += 1;
                hits += u64::from(cfar.detect(&profile, cell).is_some());
            }
        }
        let mean = expected * tested as f64;
        let sd = (mean * (1.0 - expected)).sqrt();
        assert!(
            (hits as f64 - mean).abs() < 4.0 * sd,
            "{hits} false alarms in {tested} cells, expected {mean:.1} ± {sd:.1}"
        );
    }

    #[test]
    fn os_cfar_ignores_a_second_target_in_the_training_cells() {
        let config = CfarConfig {
            kind: CfarKind::OrderedStatistic,
            guard_cells: 1,
            training_cells: 4,
            threshold_db: 10.0,
            os_rank: 0.5,
        };
        let mut profile = [1.0f32; 32];
        profile[10] = 50.0;
        profile[13] = 50.0;
        let mut os = Cfar::new(config, 32).unwrap();
        os.prepare(&profile);
        assert_eq!(os.detect(&profile, 10), Some(1.0));
        // Cell averaging would have masked it: mean (50 + 7·1) / 8 > 50 / 10.
        let mut ca = Cfar::new(
            CfarConfig {
                kind: CfarKind::CellAveraging,
                ..config
            },
            32,
        )
        .unwrap();
        ca.prepare(&profile);
        assert_eq!(ca.detect(&profile, 10), None);
    }

    #[test]
    fn edge_cells_use_the_side_that_exists() {
        let mut cfar = Cfar::new(config(CfarKind::CellAveraging, 10.0), 8).unwrap();
        let profile = [1.0f32, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 30.0];
        cfar.prepare(&profile);
        assert_eq!(cfar.detect(&profile, 7), Some(1.0));
        let mut tiny = Cfar::new(CfarConfig::default(), 1).unwrap();
        tiny.prepare(&[100.0]);
        assert_eq!(tiny.detect(&[100.0], 0), None);
    }

    #[test]
    fn bad_configurations_are_rejected() {
        let bad = |config| Cfar::new(config, 8).unwrap_err();
        assert_eq!(
            bad(CfarConfig {
                training_cells: 0,
                ..CfarConfig::default()
            }),
            CfarConfigError::NoTrainingCells
        );
        assert!(matches!(
            bad(CfarConfig {
                threshold_db: f32::NAN,
                ..CfarConfig::default()
            }),
            CfarConfigError::ThresholdNotFinite { .. }
        ));
        assert!(matches!(
            bad(CfarConfig {
                os_rank: 1.5,
                ..CfarConfig::default()
            }),
            CfarConfigError::RankOutOfRange { .. }
        ));
    }
}
