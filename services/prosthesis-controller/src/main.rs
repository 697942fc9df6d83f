//! `dimrad-prosthesis-controller`: waits for stair events, runs the
//! walking/stair-ascent mode switch and prints every decision (a line, or
//! JSON with `--json`; `prosthesis_controller::controller`); on exit it
//! prints its counters as one JSON line on stderr.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::startup::{ServiceStart, SummaryStream};
use prosthesis_controller::{cli::Args, controller};

// Counts allocations so that the controller can prove its steady state
// allocates nothing (Summary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| {
        let args = Args::parse();
        let options = args.controller_options();
        let controller = || -> anyhow::Result<()> {
            let loaded = args.config.load()?;
            let service = RealtimeService::ProsthesisController;
            ServiceStart::new(service, &loaded.settings, &args.ipc)
                .summary_to(SummaryStream::Stderr)
                .run(|started| controller::run(&options, started))?;
            Ok(())
        };
        controller().context("prosthesis controller stopped")
    })
}
