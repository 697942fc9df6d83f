//! `dimrad-dsp-worker`: radar frames and IMU samples in, one stair event
//! per frame out. Settings come from `[dsp_worker]` (and the chain's
//! `[dsp]`, `[dimensioning]`, `[imu_filter]`, `[imu_history]`) of
//! `config/dimrad.toml`, overridden by the options (`dsp_worker::cli`); on
//! exit it prints its counters as one JSON line.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::startup::ServiceStart;
use dsp_worker::{cli::Args, run};

// Counts allocations so that the worker can prove its steady state
// allocates nothing (WorkerSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| -> anyhow::Result<()> {
        let args = Args::parse();
        let loaded = args.config.load()?;
        let settings = args.worker_settings(&loaded.settings.dsp_worker);
        let chain = loaded.settings.pipeline();
        ServiceStart::new(RealtimeService::DspWorker, &loaded.settings, &args.ipc).run(
            |started| {
                run(&settings, &chain, &args.worker_options(started)).context("DSP worker stopped")
            },
        )?;
        Ok(())
    })
}
