//! `dimrad bench`: a launcher of the bench binary, `dimrad-bench`
//! (services/dimrad-bench), which sits next to this executable. Every
//! argument after `bench` goes to it unchanged (`dimrad bench --help` is the
//! bench's help); its stdout and stderr come through as it writes them, and
//! its exit code is this command's.

use std::ffi::OsString;
use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;

use anyhow::Context;
use dimrad_ipc::runtime::Shutdown;

use crate::supervisor::binaries::{ensure_binaries, own_dir};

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

/// The bench ended unsuccessfully; it has said why on its stderr.
#[derive(Debug, thiserror::Error)]
#[error("{BENCH_BINARY} exited with code {0}")]
pub struct BenchExit(pub i32);

/// Which of the bench's output streams a chunk came from.
enum Chunk {
    Out(Vec<u8>),
    Err(Vec<u8>),
}

/// Reads `stream` to its end, each piece to `chunks` as `wrap` makes it.
fn forward(
    mut stream: impl Read + Send + 'static,
    chunks: mpsc::Sender<Chunk>,
    wrap: fn(Vec<u8>) -> Chunk,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("bench-output".into())
        .spawn(move || {
            let mut buffer = [0u8; 8192];
            while let Ok(read @ 1..) = stream.read(&mut buffer) {
                if chunks.send(wrap(buffer[..read].to_vec())).is_err() {
                    break;
                }
            }
        })
}

/// Runs `dimrad-bench ARGS...` and passes its output on to `out` and `err`.
/// Ctrl-C reaches the bench, which stops its runs and still reports; this
/// launcher waits for it.
pub fn run(args: &BenchArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let dir = own_dir()?;
    ensure_binaries(&dir, &[BENCH_BINARY])?;
    let exe = dir.join(BENCH_BINARY);
    let _shutdown = Shutdown::install()?;
    let mut child = Command::new(&exe)
        .args(&args.args)
        .stdin(Stdio::inherit())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let (chunks_tx, chunks) = mpsc::channel();
    let readers = match (child.stdout.take(), child.stderr.take()) {
        (Some(stdout), Some(stderr)) => [
            forward(stdout, chunks_tx.clone(), Chunk::Out),
            forward(stderr, chunks_tx, Chunk::Err),
        ],
        _ => anyhow::bail!("{} has no stdout or stderr pipe", exe.display()),
    };
    for chunk in chunks {
        match chunk {
            Chunk::Out(bytes) => out.write_all(&bytes)?,
            Chunk::Err(bytes) => err.write_all(&bytes)?,
        }
    }
    for reader in readers {
        let _ = reader.context("cannot read the bench's output")?.join();
    }
    let status = child
        .wait()
        .with_context(|| format!("cannot wait for {}", exe.display()))?;
    match status.code() {
        Some(0) => Ok(()),
        Some(code) => Err(BenchExit(code).into()),
        None => anyhow::bail!("{} ended by {status}", exe.display()),
    }
}
