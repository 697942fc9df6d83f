//! `dimrad-imu-reader`: publishes IMU samples with γ and the gait phase
//! over iceoryx2. Settings come from `[imu_reader]` of `config/dimrad.toml`,
//! overridden by the options (`imu_reader::cli`); on exit it prints its
//! counters as one JSON line.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::runtime::ServiceEnd;
use dimrad_runtime::startup::ServiceStart;
use imu_reader::{cli::Args, run};

// Counts allocations so that the reader can prove its steady state
// allocates nothing (ImuRunSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service_until(|| -> anyhow::Result<ServiceEnd> {
        let args = Args::parse();
        let loaded = args.config.load()?;
        let settings = args.reader_settings(&loaded.settings.imu_reader);
        let summary = ServiceStart::new(RealtimeService::ImuReader, &loaded.settings, &args.ipc)
            .run(|started| {
                run(&settings, &args.run_options(started)).context("IMU reader stopped")
            })?;
        Ok(summary.service_end())
    })
}
