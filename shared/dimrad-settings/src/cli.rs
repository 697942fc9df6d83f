//! What the command lines of every process share: the `--config` option,
//! and value parsers that range-check numbers as clap reads them (a value
//! out of range is a usage error, exit code 2, naming the option).

use std::ops::RangeInclusive;
use std::path::PathBuf;

use dimrad_sim::live::LiveSimSettings;

use crate::{LoadedSettings, SettingsError};

/// Longest `--duration-s` of any command: a year, s.
pub const MAX_DURATION_S: f64 = 365.0 * 86_400.0;

/// `--config`: the settings file of a process.
#[derive(Debug, Clone, Default, PartialEq, Eq, clap::Args)]
pub struct ConfigArg {
    /// The DimRad settings file; a file given that does not exist is an
    /// error. Default: config/dimrad.toml if it exists, else the built-in
    /// defaults (said in one log line).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl ConfigArg {
    /// The process's settings ([`LoadedSettings::load`]).
    pub fn load(&self) -> Result<LoadedSettings, SettingsError> {
        LoadedSettings::load(self.config.as_deref())
    }
}

/// `--sim-seed` and `--sim-speed`: the options of the readers that
/// override their `[sim]` section.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct SimOverrides {
    /// Seed of the simulation (overrides [sim] seed).
    #[arg(long)]
    pub sim_seed: Option<u64>,
    /// Pacing speed of the simulation (overrides [sim] speed).
    #[arg(long, value_parser = f64_in(0.001..=1000.0))]
    pub sim_speed: Option<f64>,
}

impl SimOverrides {
    /// Writes the options given over `sim`.
    pub fn apply(&self, sim: &mut LiveSimSettings) {
        given_over(&mut sim.speed, &self.sim_speed);
        given_over(&mut sim.seed, &self.sim_seed);
    }
}

/// Writes an option's value over the setting it overrides, if the option
/// was given: how every process lays its command line over its settings
/// file.
pub fn given_over<T: Clone>(setting: &mut T, option: &Option<T>) {
    if let Some(value) = option {
        setting.clone_from(value);
    }
}

/// A value parser for a finite `f64` in `range`, for `#[arg(value_parser
/// = f64_in(0.0..=1.0))]`.
pub fn f64_in(
    range: RangeInclusive<f64>,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let value: f64 = text.trim().parse().map_err(|_| {
            format!(
                "expected a number from {} to {}",
                range.start(),
                range.end()
            )
        })?;
        if range.contains(&value) {
            Ok(value)
        } else {
            Err(format!(
                "expected a number from {} to {}",
                range.start(),
                range.end()
            ))
        }
    }
}

/// [`f64_in`] for an `f32` option.
pub fn f32_in(
    range: RangeInclusive<f32>,
) -> impl Fn(&str) -> Result<f32, String> + Clone + Send + Sync + 'static {
    let wide = f64_in(f64::from(*range.start())..=f64::from(*range.end()));
    move |text: &str| wide(text).map(|value| value as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_or_an_out_of_range_number_is_refused() {
        let parse = f64_in(0.0..=10.0);
        assert_eq!(parse("2.5"), Ok(2.5));
        assert_eq!(parse("10"), Ok(10.0));
        for bad in ["nan", "inf", "-1", "1e300", "x"] {
            assert_eq!(
                parse(bad),
                Err("expected a number from 0 to 10".to_owned()),
                "{bad}"
            );
        }
        assert!(f32_in(0.0..=1.0)("1e39").is_err());
    }
}
