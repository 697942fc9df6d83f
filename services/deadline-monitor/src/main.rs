//! `dimrad-deadline-monitor`: checks every stair event's latency against
//! the gait-phase budgets of `[deadline_monitor]` in `config/dimrad.toml`;
//! on exit it prints its counters as one JSON line.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use deadline_monitor::{cli::Args, run};
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::startup::ServiceStart;

// Counts allocations so that the monitor can prove its steady state
// allocates nothing (MonitorSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| -> anyhow::Result<()> {
        let args = Args::parse();
        let loaded = args.config.load()?;
        let settings = args.monitor_settings(&loaded.settings.deadline_monitor);
        ServiceStart::new(
            RealtimeService::DeadlineMonitor,
            &loaded.settings,
            &args.ipc,
        )
        .run(|started| run(&settings, &started.into()).context("deadline monitor stopped"))?;
        Ok(())
    })
}
