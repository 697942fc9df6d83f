//! `dimrad-bench` (also `dimrad bench`): see `dimrad bench --help` and
//! docs/latency.md. Logs go to stderr, the level from RUST_LOG (default
//! info).

use std::io::{self, BufWriter};

fn main() {
    dimrad::init_cli_logging();
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let mut err = io::stderr();
    let code = dimrad_bench::run(std::env::args_os(), &mut out, &mut err);
    drop(out);
    std::process::exit(code);
}
