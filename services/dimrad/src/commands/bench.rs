//! `dimrad bench`: a launcher of the bench binary, `dimrad-bench`
//! (services/dimrad-bench), which sits next to this executable. This
//! process becomes the bench (`execv`) with every argument after `bench`
//! unchanged (`dimrad bench --help` is the bench's help): its output, its
//! handling of Ctrl-C and its exit code are the command's.

use std::ffi::OsString;
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::process::Command;

use dimrad_supervisor::binaries::{ensure_binaries, own_dir};

/// The bench's executable.
pub const BENCH_BINARY: &str = "dimrad-bench";

/// Arguments of `dimrad bench`: the bench's own (see `dimrad bench --help`).
#[derive(Debug, clap::Args)]
#[command(disable_help_flag = true)]
pub struct BenchArgs {
    /// The bench's arguments, passed on unchanged.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    pub args: Vec<OsString>,
}

/// Replaces this process with `dimrad-bench ARGS...`; returns only if that
/// fails.
pub fn run(args: &BenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let dir = own_dir()?;
    ensure_binaries(&dir, &[BENCH_BINARY])?;
    let exe = dir.join(BENCH_BINARY);
    out.flush()?;
    let error = Command::new(&exe).args(&args.args).exec();
    Err(anyhow::Error::new(error).context(format!("cannot start {}", exe.display())))
}
