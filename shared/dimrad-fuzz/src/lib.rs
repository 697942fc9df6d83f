//! One fuzz driver for every decoder of external input.
//!
//! Each [`Target`] generates inputs — pure noise, or valid data mutated
//! (bytes flipped, inserted, deleted, lengths and counters corrupted, parts
//! repeated, the input cut short) — feeds them to the decoder the way the
//! product does (streams in random chunks), and after every input checks
//! that the decoder's accounting balances. A panic anywhere fails the run;
//! a broken invariant panics with the input's number and seed.
//!
//! ```
//! use dimrad_fuzz::{run, Target};
//! let report = run(Target::Wt901, 200, 1);
//! assert_eq!(report.inputs, 200);
//! ```

pub mod counters;
pub mod mutate;
pub mod targets;

use std::fmt;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use counters::Counters;
use counters::FuzzTarget;

/// A decoder under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// The TI mmWave `.cfg` parser (`dimrad_core::radar_config`).
    Cfg,
    /// The UART TLV stream decoder (`dimrad_core::tlv`).
    Tlv,
    /// DCA1000 raw-mode UDP packets and frame reassembly
    /// (`dimrad_core::dca1000::FrameAssembler`).
    Dca1000,
    /// The WT901 serial protocol (`dimrad_core::wt901`).
    Wt901,
    /// The `imu.csv` reader (`dimrad_recording::imu_csv`).
    ImuCsv,
    /// The settings document (`dimrad_settings::Settings`).
    Settings,
    /// The enhancement network's model file
    /// (`dimrad_dimensioning::network`).
    Model,
}

impl Target {
    /// Every target, in the order `--target all` runs them.
    pub const ALL: [Target; 7] = [
        Target::Cfg,
        Target::Tlv,
        Target::Dca1000,
        Target::Wt901,
        Target::ImuCsv,
        Target::Settings,
        Target::Model,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Target::Cfg => "cfg",
            Target::Tlv => "tlv",
            Target::Dca1000 => "dca1000",
            Target::Wt901 => "wt901",
            Target::ImuCsv => "imu-csv",
            Target::Settings => "settings",
            Target::Model => "model",
        }
    }
}

/// What one target's run did.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target.
    pub target: Target,
    /// Inputs generated and decoded.
    pub inputs: u64,
    /// Bytes of all inputs.
    pub bytes: u64,
    /// The target's own counters (accepted, rejected, skipped, ...).
    pub counters: Counters,
    /// Wall time of the run.
    pub elapsed: Duration,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} inputs, {} bytes, {:.1} s, no panic, accounting balanced;",
            self.target.name(),
            self.inputs,
            self.bytes,
            self.elapsed.as_secs_f64()
        )?;
        for (name, value) in self.counters.iter() {
            write!(f, " {name} {value}")?;
        }
        Ok(())
    }
}

/// Runs `inputs` inputs of `target` from `seed`; panics (naming the input)
/// if the decoder panics or its accounting does not balance.
pub fn run(target: Target, inputs: u64, seed: u64) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fuzz: Box<dyn FuzzTarget> = match target {
        Target::Cfg => Box::new(targets::cfg::CfgTarget::new()),
        Target::Tlv => Box::new(targets::tlv::TlvTarget::new()),
        Target::Dca1000 => Box::new(targets::dca1000::Dca1000Target::new()),
        Target::Wt901 => Box::new(targets::wt901::Wt901Target::new()),
        Target::ImuCsv => Box::new(targets::imu_csv::ImuCsvTarget::new()),
        Target::Settings => Box::new(targets::settings::SettingsTarget::new()),
        Target::Model => Box::new(targets::model::ModelTarget::new()),
    };
    let mut counters = Counters::default();
    let mut bytes = 0;
    let start = Instant::now();
    for input in 0..inputs {
        bytes += fuzz.one(&mut rng, input, &mut counters);
    }
    Report {
        target,
        inputs,
        bytes,
        counters,
        elapsed: start.elapsed(),
    }
}
