//! `dimrad-deadline-monitor`: checks every stair event's latency against
//! the gait-phase budgets of `[deadline_monitor]` in `config/dimrad.toml`;
//! on exit it prints its counters as one JSON line.

use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use deadline_monitor::{run, MonitorOptions};
use dimrad_runtime::realtime::{set_up, RealtimeService};
use dimrad_runtime::runtime::Shutdown;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::ConfigArg;

// Counts allocations so that the monitor can prove its steady state
// allocates nothing (MonitorSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's deadline monitor.
#[derive(Debug, Parser)]
#[command(name = "dimrad-deadline-monitor", version)]
struct Args {
    /// The settings file (this process uses [deadline_monitor], [ipc] and
    /// [realtime]).
    #[command(flatten)]
    config: ConfigArg,
    /// Report interval in ms (overrides report_interval_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    report_interval_ms: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    ipc: IpcOverrides,
}

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(real_main)
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let loaded = args.config.load()?;
    let mut settings = loaded.settings.deadline_monitor;
    if let Some(ms) = args.report_interval_ms {
        settings.report_interval_ms = ms;
    }
    let realtime = loaded
        .settings
        .realtime_settings(RealtimeService::DeadlineMonitor)?;
    set_up(RealtimeService::DeadlineMonitor, &realtime);
    let options = MonitorOptions {
        ipc: loaded.settings.ipc.resolve(&args.ipc),
        shutdown: Shutdown::install()?,
    };
    let summary = run(&settings, &options).context("deadline monitor stopped")?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
