//! What every fuzz target implements, and the named counters it keeps.

use rand_chacha::ChaCha8Rng;

/// Named counters a target accumulates over its inputs.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Counters(Vec<(&'static str, u64)>);

impl Counters {
    /// Adds `value` to the counter `name` (created at 0).
    pub fn add(&mut self, name: &'static str, value: u64) {
        match self.0.iter_mut().find(|(n, _)| *n == name) {
            Some((_, total)) => *total += value,
            None => self.0.push((name, value)),
        }
    }

    /// Every counter with its total, in the order they were first added.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        self.0.iter().copied()
    }

    /// The counter `name` (0 if never added to).
    pub fn get(&self, name: &str) -> u64 {
        self.0
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(0, |(_, v)| *v)
    }
}

/// One target's state across inputs.
pub(crate) trait FuzzTarget {
    /// Generates input number `input`, decodes it, checks the accounting,
    /// adds to `counters`; returns the input's size in bytes.
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64;
}
