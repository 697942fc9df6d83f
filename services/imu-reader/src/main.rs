//! `dimrad-imu-reader`: publishes IMU samples with γ and the gait phase
//! over iceoryx2. Settings come from `[imu_reader]` of `config/dimrad.toml`,
//! overridden by the options below; on exit it prints its counters as one
//! JSON line.

use std::path::PathBuf;
use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_ipc::realtime::{set_up, RealtimeService};
use dimrad_ipc::runtime::{ServiceEnd, Shutdown};
use dimrad_ipc::settings::{load_section, IpcOverrides};
use imu_reader::{run, ImuReaderSettings, ImuRunOptions, ImuSourceChoice, MountChoice};

// Counts allocations so that the reader can prove its steady state
// allocates nothing (ImuRunSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's IMU reader.
#[derive(Debug, Parser)]
#[command(name = "dimrad-imu-reader", version)]
struct Args {
    /// The DimRad settings file ([imu_reader] and [ipc] sections).
    #[arg(long, default_value = "config/dimrad.toml")]
    config: PathBuf,
    /// The source (overrides [imu_reader] source).
    #[arg(long, value_enum)]
    source: Option<ImuSourceChoice>,
    /// The WT901's serial port (overrides port).
    #[arg(long)]
    port: Option<PathBuf>,
    /// Its baud rate (overrides baud).
    #[arg(long)]
    baud: Option<u32>,
    /// How the module is mounted (overrides mount).
    #[arg(long, value_enum)]
    mount: Option<MountChoice>,
    /// Serial silence in ms that counts as device loss (overrides data_timeout_ms).
    #[arg(long)]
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
    #[arg(long)]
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
    dimrad_ipc::runtime::run_service_until(real_main)
}

fn real_main() -> anyhow::Result<ServiceEnd> {
    let args = Args::parse();
    let mut settings = if args.config.exists() {
        let mut settings = load_section::<ImuReaderSettings>(&args.config, "imu_reader")?;
        settings.filter = load_section(&args.config, "imu_filter")?;
        settings.sim = load_section(&args.config, "sim")?;
        settings
    } else {
        ImuReaderSettings::default()
    };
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
    let config = args.config.exists().then_some(args.config.as_path());
    set_up(RealtimeService::ImuReader, config, &settings.realtime)?;
    let options = ImuRunOptions {
        ipc: args.ipc.settings(config)?,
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
