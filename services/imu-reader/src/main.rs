//! `dimrad-imu-reader`: publishes IMU samples with γ and the gait phase
//! over iceoryx2. Settings come from `[imu_reader]` of `config/dimrad.toml`,
//! overridden by the options below; on exit it prints its counters as one
//! JSON line.

use std::path::PathBuf;
use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_runtime::realtime::{set_up, RealtimeService};
use dimrad_runtime::runtime::{ServiceEnd, Shutdown};
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{f64_in, ConfigArg};
use imu_reader::{run, ImuRunOptions, ImuSourceChoice, MountChoice};

// Counts allocations so that the reader can prove its steady state
// allocates nothing (ImuRunSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's IMU reader.
#[derive(Debug, Parser)]
#[command(name = "dimrad-imu-reader", version)]
struct Args {
    /// The settings file (this process uses [imu_reader], [imu_filter],
    /// [sim], [ipc] and [realtime]).
    #[command(flatten)]
    config: ConfigArg,
    /// The source (overrides [imu_reader] source).
    #[arg(long, value_enum)]
    source: Option<ImuSourceChoice>,
    /// The WT901's serial port (overrides port).
    #[arg(long)]
    port: Option<PathBuf>,
    /// Its baud rate (overrides baud).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1200..=12_000_000))]
    baud: Option<u32>,
    /// How the module is mounted (overrides mount).
    #[arg(long, value_enum)]
    mount: Option<MountChoice>,
    /// Serial silence in ms that counts as device loss (overrides data_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    data_timeout_ms: Option<u64>,
    /// The imu.csv to replay (overrides csv).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Replay or simulate as fast as possible.
    #[arg(long)]
    no_pace: bool,
    /// Seed of the simulation (overrides [sim] seed).
    #[arg(long)]
    sim_seed: Option<u64>,
    /// Pacing speed of the simulation (overrides [sim] speed).
    #[arg(long, value_parser = f64_in(0.001..=1000.0))]
    sim_speed: Option<f64>,
    /// Stop after this many samples.
    #[arg(long, default_value_t = 0)]
    samples: u64,
    /// Sensor-clock time in ns of the csv's or simulation's t = 0 (default: now).
    #[arg(long)]
    clock_origin_ns: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    ipc: IpcOverrides,
}

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service_until(real_main)
}

fn real_main() -> anyhow::Result<ServiceEnd> {
    let args = Args::parse();
    let loaded = args.config.load()?;
    let mut settings = loaded.settings.imu_reader.clone();
    if let Some(source) = args.source {
        settings.source = source;
    }
    if let Some(port) = &args.port {
        settings.port = port.clone();
    }
    if let Some(baud) = args.baud {
        settings.baud = baud;
    }
    if let Some(mount) = args.mount {
        settings.mount = mount;
    }
    if let Some(ms) = args.data_timeout_ms {
        settings.data_timeout_ms = ms;
    }
    if let Some(csv) = &args.csv {
        settings.csv = csv.clone();
    }
    if args.no_pace {
        settings.pace = false;
        settings.sim.pace = false;
    }
    if let Some(speed) = args.sim_speed {
        settings.sim.speed = speed;
    }
    if let Some(seed) = args.sim_seed {
        settings.sim.seed = seed;
    }
    let realtime = loaded
        .settings
        .realtime_settings(RealtimeService::ImuReader)?;
    set_up(RealtimeService::ImuReader, &realtime);
    let options = ImuRunOptions {
        ipc: loaded.settings.ipc.resolve(&args.ipc),
        shutdown: Shutdown::install()?,
        max_samples: args.samples,
        clock_origin_ns: args.clock_origin_ns,
    };
    let summary = run(&settings, &options).context("IMU reader stopped")?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(if summary.csv_error.is_some() {
        ServiceEnd::StreamEnded
    } else {
        ServiceEnd::Finished
    })
}
