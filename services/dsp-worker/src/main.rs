//! `dimrad-dsp-worker`: radar frames and IMU samples in, one stair event
//! per frame out. Settings come from `[dsp_worker]` (and the chain's
//! `[dsp]`, `[dimensioning]`, `[imu_filter]`, `[imu_history]`) of
//! `config/dimrad.toml`, overridden by the options below; on exit it prints
//! its counters as one JSON line.

use std::path::PathBuf;
use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::{set_up, RealtimeService};
use dimrad_runtime::runtime::Shutdown;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{f32_in, ConfigArg};
use dsp_worker::{run, RadarInput, WaitStrategy, WorkerOptions};

// Counts allocations so that the worker can prove its steady state
// allocates nothing (WorkerSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's DSP/dimensioning worker.
#[derive(Debug, Parser)]
#[command(name = "dimrad-dsp-worker", version)]
struct Args {
    /// The settings file.
    #[command(flatten)]
    config: ConfigArg,
    /// Which radar frames to read (overrides radar_input).
    #[arg(long, value_enum)]
    radar_input: Option<RadarInput>,
    /// The radar configuration of the frames (overrides radar_cfg).
    #[arg(long)]
    radar_cfg: Option<PathBuf>,
    /// The network's model file; "" for none (overrides model).
    #[arg(long)]
    model: Option<String>,
    /// Mount height h_i, cm (overrides mount_height_cm).
    #[arg(long, value_parser = f32_in(0.1..=500.0))]
    mount_height_cm: Option<f32>,
    /// Mount tilt τ, degrees (overrides mount_tilt_deg).
    #[arg(long, allow_hyphen_values = true, value_parser = f32_in(-89.9..=89.9))]
    mount_tilt_deg: Option<f32>,
    /// How to wait for the next frame (overrides wait_strategy).
    #[arg(long, value_enum)]
    wait_strategy: Option<WaitStrategy>,
    /// Sensor-clock time in ns of the chain's t = 0 (the replay origin).
    #[arg(long, default_value_t = 0)]
    clock_origin_ns: u64,
    /// Stop after this many frames (default: run until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    frames: u64,
    /// Start the chain from a recording's worker_state.bin.
    #[arg(long)]
    restore_state: Option<PathBuf>,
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
    let mut settings = loaded.settings.dsp_worker.clone();
    let chain = loaded.settings.pipeline();
    if let Some(input) = args.radar_input {
        settings.radar_input = input;
    }
    if let Some(path) = &args.radar_cfg {
        settings.radar_cfg = path.clone();
    }
    if let Some(path) = &args.model {
        settings.model = PathBuf::from(path);
    }
    if let Some(height) = args.mount_height_cm {
        settings.mount_height_cm = height;
    }
    if let Some(strategy) = args.wait_strategy {
        settings.wait_strategy = strategy;
    }
    if let Some(tilt) = args.mount_tilt_deg {
        settings.mount_tilt_deg = tilt;
    }
    let realtime = loaded
        .settings
        .realtime_settings(RealtimeService::DspWorker)?;
    set_up(RealtimeService::DspWorker, &realtime);
    let options = WorkerOptions {
        ipc: loaded.settings.ipc.resolve(&args.ipc),
        shutdown: Shutdown::install()?,
        clock_origin_ns: args.clock_origin_ns,
        max_frames: args.frames,
        restore_state: args.restore_state,
    };
    let summary = run(&settings, &chain, &options).context("DSP worker stopped")?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
