//! Range checks of settings: every section of `config/dimrad.toml` checks
//! its keys with these before anything starts, and an out-of-range value
//! is an [`InvalidSetting`] naming the key, the value and the allowed range.
//!
//! ```
//! use dimrad_core::settings::{check_range, InvalidSetting};
//!
//! assert!(check_range("window", 64usize, 1, 100_000).is_ok());
//! let error = check_range("window", 0usize, 1, 100_000).unwrap_err();
//! assert_eq!(error.within("dimensioning.tracking").to_string(),
//!            "dimensioning.tracking.window = 0: expected 1 to 100000");
//! ```

use core::fmt::Display;

use thiserror::Error;

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{key} = {value}: expected {expected}")]
pub struct InvalidSetting {
    /// The key, dotted from the top of the file once
    /// [`InvalidSetting::within`] has added the sections.
    pub key: String,
    /// The value as given.
    pub value: String,
    /// What is allowed.
    pub expected: String,
}

impl InvalidSetting {
    /// `key = value` is not what `expected` describes.
    pub fn new(key: &str, value: impl Display, expected: impl Into<String>) -> Self {
        Self {
            key: key.to_owned(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error with its key inside `section` (`section.key`).
    pub fn within(mut self, section: &str) -> Self {
        self.key = format!("{section}.{}", self.key);
        self
    }
}

/// `value` must lie in `min..=max` (a NaN never does).
pub fn check_range<T: PartialOrd + Display>(
    key: &str,
    value: T,
    min: T,
    max: T,
) -> Result<(), InvalidSetting> {
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, value, format!("{min} to {max}")))
    }
}

/// `value` must be finite, above 0 and at most `max`.
pub fn check_positive<T: PartialOrd + Display + Default>(
    key: &str,
    value: T,
    max: T,
) -> Result<(), InvalidSetting> {
    if value > T::default() && value <= max {
        Ok(())
    } else {
        Err(InvalidSetting::new(
            key,
            value,
            format!("more than 0, at most {max}"),
        ))
    }
}

/// `value` must be a finite number (an `inf` or a NaN is refused).
pub fn check_finite(key: &str, value: f64) -> Result<(), InvalidSetting> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, value, "a finite number"))
    }
}

/// `value` must be a power of two in `min..=max`.
pub fn check_power_of_two(
    key: &str,
    value: usize,
    min: usize,
    max: usize,
) -> Result<(), InvalidSetting> {
    if value.is_power_of_two() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(InvalidSetting::new(
            key,
            value,
            format!("a power of two from {min} to {max}"),
        ))
    }
}

/// `low` (named `low_key`) must not exceed `high` (named `high_key`); the
/// error names `low_key`.
pub fn check_order<T: PartialOrd + Display>(
    low_key: &str,
    low: T,
    high_key: &str,
    high: T,
) -> Result<(), InvalidSetting> {
    if low <= high {
        Ok(())
    } else {
        Err(InvalidSetting::new(
            low_key,
            low,
            format!("at most {high_key} ({high})"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_is_in_no_range() {
        assert!(check_range("x", f64::NAN, 0.0, 1.0).is_err());
        assert!(check_positive("x", f32::NAN, 1.0).is_err());
        assert!(check_finite("x", f64::INFINITY).is_err());
        assert!(check_order("low", f32::NAN, "high", 1.0).is_err());
    }

    #[test]
    fn bounds_are_included() {
        assert!(check_range("x", 1u64, 1, 2).is_ok());
        assert!(check_range("x", 2u64, 1, 2).is_ok());
        assert!(check_positive("x", 0.0f64, 1.0).is_err());
        assert!(check_power_of_two("x", 3, 1, 64).is_err());
        assert!(check_power_of_two("x", 128, 1, 64).is_err());
        assert!(check_power_of_two("x", 64, 1, 64).is_ok());
    }
}
