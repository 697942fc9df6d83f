//! End-to-end tests of DimRad (in this crate's `tests/` folder) and the few
//! helpers they share: running the `dimrad` command line in-process and
//! reading its JSON Lines output.

use std::path::{Path, PathBuf};

/// What one `dimrad` invocation produced.
#[derive(Debug)]
pub struct CliOutput {
    /// The exit code.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl CliOutput {
    /// Standard output parsed as JSON Lines (panics with the offending line
    /// if one is not JSON).
    pub fn json_lines(&self) -> Vec<serde_json::Value> {
        self.stdout
            .lines()
            .map(|line| {
                serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
            })
            .collect()
    }
}

/// Runs `dimrad ARGS...` through the same entry point as the binary.
pub fn dimrad(args: &[&str]) -> CliOutput {
    let mut stdout = Vec::new();
    let mut stderr = Vec::new();
    let argv = std::iter::once("dimrad").chain(args.iter().copied());
    let code = dimrad::run(argv, &mut stdout, &mut stderr);
    CliOutput {
        code,
        stdout: String::from_utf8(stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(stderr).expect("stderr is UTF-8"),
    }
}

/// The repository's top folder (for shipped configs and fixtures).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the repository")
        .to_path_buf()
}

/// A path in the repository, as a string for command lines.
pub fn repo_path(relative: &str) -> String {
    repo_root().join(relative).display().to_string()
}
