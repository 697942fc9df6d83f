//! `dimrad-radar-reader`: publishes the radar's frames over iceoryx2.
//! Settings come from `[radar_reader]` of `config/dimrad.toml`, overridden
//! by the options (`radar_reader::cli`); on exit it prints its counters as
//! one JSON line.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::startup::ServiceStart;
use radar_reader::{cli::Args, run};

// Counts allocations so that the reader can prove its steady state
// allocates nothing (RunSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| -> anyhow::Result<()> {
        let args = Args::parse();
        let loaded = args.config.load()?;
        let reader = args.reader_settings(&loaded.settings.radar_reader);
        ServiceStart::new(RealtimeService::RadarReader, &loaded.settings, &args.ipc).run(
            |started| run(&reader, &args.run_options(started)).context("radar reader stopped"),
        )?;
        Ok(())
    })
}
