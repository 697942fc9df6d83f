//! `dimrad-bench`: the latency of the real multi-process pipeline on
//! simulated sensors, per stage and end to end, on shared memory and on the
//! copying Unix-socket transport, next to one raw iceoryx2 hop and the same
//! hop over a Unix domain socket between two processes, measured in the
//! same run (docs/latency.md). `dimrad bench` launches this binary.

use std::ffi::OsString;
use std::io::Write;

use clap::Parser;

mod args;
mod bridge_hop;
mod hop;
mod hop_sender;
mod latency;
mod peer;
mod pipeline;
mod plot;
mod receiving_end;
mod reference;
mod reference_peer;
mod report;
mod stall_probe;
mod stats;
mod stress;
mod threads;

pub use args::{LatencyArgs, ModeArg, MAX_BENCH_FRAMES};
pub use reference_peer::ReferencePeerArgs;

/// Benchmarks of the running system.
#[derive(Debug, Parser)]
#[command(name = "dimrad bench", bin_name = "dimrad bench", version, about, long_about = None)]
pub struct BenchCli {
    /// Which benchmark.
    #[command(subcommand)]
    pub command: BenchCommand,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Latency of the running pipeline on simulated sensors, per stage and
    /// end to end, with iceoryx2 and Unix-socket reference hops.
    Latency(LatencyArgs),
    /// The sending process of one reference stream, started by
    /// `bench latency` (internal).
    #[command(hide = true)]
    ReferencePeer(ReferencePeerArgs),
}

/// Parses `args` (program name first) and runs the benchmark, the table to
/// `out` and diagnostics to `err`; returns the exit code (0, 1 when it
/// failed, 2 for a malformed command line), as `dimrad` does.
pub fn run<I, T>(args: I, out: &mut dyn Write, err: &mut dyn Write) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match BenchCli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(parse_error) => return dimrad::report_usage(&parse_error, out, err),
    };
    let result = match &cli.command {
        BenchCommand::Latency(args) => latency::run(args, out, err),
        BenchCommand::ReferencePeer(args) => reference_peer::run_peer(args, out),
    };
    dimrad::exit_code(result.and_then(|()| Ok(out.flush()?)), err)
}
