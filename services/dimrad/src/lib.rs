//! The `dimrad` command line as a library, so that tests drive the very code
//! the binary runs: [`run`] takes the arguments and the two output streams
//! and returns the process exit code.

use std::ffi::OsString;
use std::io::{self, Write};

use clap::Parser;

mod commands;

pub use commands::Command;

/// What the latency bench (services/dimrad-bench) shares with the command
/// line: the options that say where the running system is, and the plots'
/// font.
pub mod system {
    pub use crate::commands::ipc_args::IpcArgs;
    pub use crate::commands::plot::register_embedded_font;
}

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
        Err(parse_error) => return report_usage(&parse_error, out, err),
    };
    exit_code(
        cli.command.run(out, err).and_then(|()| Ok(out.flush()?)),
        err,
    )
}

/// Writes a command-line parse error (or the help or version it stands
/// for) and returns its exit code: [`EXIT_USAGE`], or 0 for help and
/// version.
pub fn report_usage(parse_error: &clap::Error, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let stream: &mut dyn Write = if parse_error.use_stderr() { err } else { out };
    let _ = write!(stream, "{}", parse_error.render());
    if parse_error.use_stderr() {
        EXIT_USAGE
    } else {
        0
    }
}

/// The exit code of a command's `result`: 0 on success (and for a closed
/// output pipe), else [`EXIT_FAILURE`] after writing the error with its
/// causes to `err`.
pub fn exit_code(result: anyhow::Result<()>, err: &mut dyn Write) -> i32 {
    match result {
        Ok(()) => 0,
        Err(error) if is_broken_pipe(&error) => 0,
        Err(error) => {
            let _ = writeln!(err, "error: {error:#}");
            EXIT_FAILURE
        }
    }
}

/// Logs of a command-line tool: to stderr, the level from RUST_LOG
/// (default info).
pub fn init_cli_logging() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(io::stderr)
        .init();
}

/// A closed output pipe (`dimrad tlv FILE | head`) ends the command quietly.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error
        .chain()
        .filter_map(|cause| cause.downcast_ref::<io::Error>())
        .any(|io_error| io_error.kind() == io::ErrorKind::BrokenPipe)
}
