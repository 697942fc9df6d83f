//! `dimrad`: the DimRad command line (see `dimrad --help`). Logs (of
//! `dimrad run` and `dimrad monitor`) go to stderr, the level from RUST_LOG
//! (default info).

use std::io::{self, BufWriter};

use alloc_counter::CountingAllocator;

// Counts allocations so that `dimrad record` can prove its per-frame path
// allocates nothing (recorder.json: steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(io::stderr)
        .init();
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let code = dimrad::run(std::env::args_os(), &mut out, &mut io::stderr());
    drop(out);
    std::process::exit(code);
}
