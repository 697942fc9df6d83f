//! `dimrad-bridge`: republishes the leg's stair events and deadline reports
//! (and optionally its target lists) on zenoh, as `[bridge]` of
//! `config/dimrad.toml` and its zenoh configuration file say; on exit it
//! prints its counters as one JSON line.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use dimrad_bridge::{cli::Args, run};
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::startup::ServiceStart;

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| -> anyhow::Result<()> {
        let args = Args::parse();
        let loaded = args.config.load()?;
        let settings = args.bridge_settings(&loaded.settings.bridge)?;
        ServiceStart::new(RealtimeService::Bridge, &loaded.settings, &args.ipc)
            .run(|started| run(&settings, &started.into()).context("bridge stopped"))?;
        Ok(())
    })
}
