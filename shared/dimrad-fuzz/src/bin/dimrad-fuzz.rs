//! `dimrad-fuzz [--target NAME|all] [--inputs N] [--seed S]`: fuzzes the
//! decoders of external input (scripts/fuzz). Prints one line per target:
//! inputs, bytes, time and the target's counters; exits non-zero (with the
//! panic's message naming the input) if a decoder panicked or its
//! accounting did not balance.

use clap::Parser;
use dimrad_fuzz::{run, Target};

/// Fuzzes DimRad's decoders with random and mutated inputs.
#[derive(Debug, Parser)]
struct Args {
    /// The decoder (`all`: every one in turn).
    #[arg(long, default_value = "all")]
    target: String,
    /// Inputs per decoder.
    #[arg(long, default_value_t = 1_000_000)]
    inputs: u64,
    /// Seed of the input generator (same seed, same inputs).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let targets: Vec<Target> = if args.target == "all" {
        Target::ALL.to_vec()
    } else {
        match Target::ALL.iter().find(|t| t.name() == args.target) {
            Some(target) => vec![*target],
            None => {
                let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
                eprintln!(
                    "unknown target {:?}: expected all, {}",
                    args.target,
                    names.join(", ")
                );
                return std::process::ExitCode::from(2);
            }
        }
    };
    for target in targets {
        println!("{}", run(target, args.inputs, args.seed));
    }
    std::process::ExitCode::SUCCESS
}
