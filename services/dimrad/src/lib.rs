//! The `dimrad` command line as a library, so that tests drive the very code
//! the binary runs: [`run`] takes the arguments and the two output streams
//! and returns the process exit code.

use std::ffi::OsString;
use std::io::{self, Write};

use clap::Parser;

mod commands;
mod supervisor;

pub use commands::Command;

/// Exit code for a failed command (bad input, unreadable file, ...).
pub const EXIT_FAILURE: i32 = 1;
/// Exit code for a malformed command line.
pub const EXIT_USAGE: i32 = 2;

/// DimRad: radar perception of stair depth and height for a powered
/// prosthetic leg.
#[derive(Debug, Parser)]
#[command(name = "dimrad", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Parses `args` (program name first) and runs the command, writing results
/// to `out` and diagnostics to `err`. Returns the exit code: 0 on success,
/// [`EXIT_FAILURE`] when the command failed, [`EXIT_USAGE`] for a bad
/// command line.
pub fn run<I, T>(args: I, out: &mut dyn Write, err: &mut dyn Write) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(parse_error) => {
            let stream: &mut dyn Write = if parse_error.use_stderr() { err } else { out };
            let _ = write!(stream, "{}", parse_error.render());
            return if parse_error.use_stderr() {
                EXIT_USAGE
            } else {
                0
            };
        }
    };
    match cli.command.run(out, err).and_then(|()| Ok(out.flush()?)) {
        Ok(()) => 0,
        Err(error) if is_broken_pipe(&error) => 0,
        Err(error) => {
            let _ = writeln!(err, "error: {error:#}");
            EXIT_FAILURE
        }
    }
}

/// A closed output pipe (`dimrad tlv FILE | head`) ends the command quietly.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error
        .chain()
        .filter_map(|cause| cause.downcast_ref::<io::Error>())
        .any(|io_error| io_error.kind() == io::ErrorKind::BrokenPipe)
}
