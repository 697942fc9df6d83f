//! Finding the service binaries: they sit next to the `dimrad` executable
//! (`target/debug`, `target/release` or an install directory).
//!
//! Decision: a supervisor on a prosthesis never builds software, so a
//! missing binary is an error that says which command builds it. The one
//! exception is `cargo run -p dimrad -- run`: cargo builds only the `dimrad`
//! package, so when cargo started us (it sets `CARGO`) and binaries are
//! missing, we ask that same cargo to build the workspace's binaries in our
//! profile first (docs/running.md).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};

/// The service binaries `dimrad run` starts.
pub const SERVICE_BINARIES: [&str; 4] = [
    "dimrad-radar-reader",
    "dimrad-imu-reader",
    "dimrad-dsp-worker",
    "dimrad-deadline-monitor",
];

/// The bridge `dimrad run --bridge` starts too.
pub const BRIDGE_BINARY: &str = "dimrad-bridge";

/// The directory of the running executable.
pub fn own_dir() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find the dimrad executable")?;
    Ok(exe
        .parent()
        .context("the dimrad executable has no directory")?
        .to_path_buf())
}

fn missing(dir: &Path, names: &[&'static str]) -> Vec<&'static str> {
    names
        .iter()
        .copied()
        .filter(|name| !dir.join(name).is_file())
        .collect()
}

/// Makes sure every binary of `names` is in `dir`; builds the workspace's
/// binaries with cargo when cargo started us, else fails naming the command.
pub fn ensure_binaries(dir: &Path, names: &[&'static str]) -> anyhow::Result<()> {
    let absent = missing(dir, names);
    if absent.is_empty() {
        return Ok(());
    }
    let release = dir.file_name().is_some_and(|name| name == "release");
    let profile_flag = if release { " --release" } else { "" };
    let Some(cargo) = std::env::var_os("CARGO") else {
        bail!(
            "{} not found next to {}: build every binary with `cargo build{profile_flag} \
             --workspace` (or install them into one directory)",
            absent.join(", "),
            dir.display()
        );
    };
    tracing::info!(missing = %absent.join(", "), "building the binaries with cargo");
    let mut command = Command::new(cargo);
    command.args(["build", "--workspace", "--bins"]);
    if release {
        command.arg("--release");
    }
    let status = command.status().context("cannot run cargo")?;
    let absent = missing(dir, names);
    if !status.success() || !absent.is_empty() {
        bail!(
            "building the binaries failed ({status}); still missing: {}",
            absent.join(", ")
        );
    }
    Ok(())
}
