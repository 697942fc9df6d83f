//! `dimrad-deadline-monitor`: checks every stair event's latency against
//! the gait-phase budgets of `[deadline_monitor]` in `config/dimrad.toml`;
//! on exit it prints its counters as one JSON line.

use std::path::PathBuf;
use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use deadline_monitor::{run, DeadlineMonitorSettings, MonitorOptions};
use dimrad_ipc::realtime::{set_up, RealtimeService};
use dimrad_ipc::runtime::Shutdown;
use dimrad_ipc::settings::{load_section, IpcOverrides};

// Counts allocations so that the monitor can prove its steady state
// allocates nothing (MonitorSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's deadline monitor.
#[derive(Debug, Parser)]
#[command(name = "dimrad-deadline-monitor", version)]
struct Args {
    /// The DimRad settings file ([deadline_monitor] and [ipc] sections).
    #[arg(long, default_value = "config/dimrad.toml")]
    config: PathBuf,
    /// Report interval in ms (overrides report_interval_ms).
    #[arg(long)]
    report_interval_ms: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    ipc: IpcOverrides,
}

fn main() -> ExitCode {
    dimrad_ipc::runtime::run_service(real_main)
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let config = args.config.exists().then_some(args.config.as_path());
    let mut settings = match config {
        Some(path) => load_section::<DeadlineMonitorSettings>(path, "deadline_monitor")?,
        None => DeadlineMonitorSettings::default(),
    };
    if let Some(ms) = args.report_interval_ms {
        settings.report_interval_ms = ms;
    }
    set_up(RealtimeService::DeadlineMonitor, config, &settings.realtime)?;
    let options = MonitorOptions {
        ipc: args.ipc.settings(config)?,
        shutdown: Shutdown::install()?,
    };
    let summary = run(&settings, &options).context("deadline monitor stopped")?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
