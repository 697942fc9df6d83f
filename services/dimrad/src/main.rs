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
    dimrad::init_cli_logging();
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let code = dimrad::run(std::env::args_os(), &mut out, &mut io::stderr());
    drop(out);
    std::process::exit(code);
}
