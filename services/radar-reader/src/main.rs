//! `dimrad-radar-reader`: publishes the radar's frames over iceoryx2.
//! Settings come from `[radar_reader]` of `config/dimrad.toml`, overridden
//! by the options below; on exit it prints its counters as one JSON line.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use alloc_counter::CountingAllocator;
use anyhow::Context;
use clap::Parser;
use dimrad_ipc::IpcSettings;
use dimrad_runtime::realtime::{set_up, RealtimeService, RealtimeSettings};
use dimrad_runtime::runtime::Shutdown;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{f64_in, ConfigArg};
use radar_reader::settings::ReplayFile;
use radar_reader::{run, RadarReaderSettings, ResumePoint, RunOptions, SourceChoice};

// Counts allocations so that the reader can prove its steady state
// allocates nothing (RunSummary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// DimRad's radar reader.
#[derive(Debug, Parser)]
#[command(name = "dimrad-radar-reader", version)]
struct Args {
    /// The settings file (this process uses [radar_reader], [sim], [ipc]
    /// and [realtime]).
    #[command(flatten)]
    config: ConfigArg,
    /// The source (overrides [radar_reader] source).
    #[arg(long, value_enum)]
    source: Option<SourceChoice>,
    /// The radar .cfg sent to the device (overrides radar_cfg).
    #[arg(long)]
    radar_cfg: Option<PathBuf>,
    /// The IWR1642's CLI port (overrides [radar_reader.uart] cli_port).
    #[arg(long)]
    cli_port: Option<PathBuf>,
    /// The IWR1642's data port (overrides [radar_reader.uart] data_port).
    #[arg(long)]
    data_port: Option<PathBuf>,
    /// CLI reply timeout in ms (overrides reply_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    reply_timeout_ms: Option<u64>,
    /// Data-port silence in ms that counts as device loss (overrides data_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    data_timeout_ms: Option<u64>,
    /// Address the DCA1000 stream arrives on (overrides [radar_reader.dca1000] bind).
    #[arg(long)]
    dca_bind: Option<SocketAddr>,
    /// The only sender taken, port 0 for any port (overrides [radar_reader.dca1000] source).
    #[arg(long)]
    dca_source: Option<SocketAddr>,
    /// The recording to replay (overrides [radar_reader.replay] recording).
    #[arg(long)]
    recording: Option<PathBuf>,
    /// Which capture of the recording to replay.
    #[arg(long, value_enum)]
    replay_file: Option<ReplayFile>,
    /// Replay or simulate as fast as possible instead of at the frame period.
    #[arg(long)]
    no_pace: bool,
    /// Seed of the simulation (overrides [sim] seed).
    #[arg(long)]
    sim_seed: Option<u64>,
    /// Pacing speed of the simulation (overrides [sim] speed).
    #[arg(long, value_parser = f64_in(0.001..=1000.0))]
    sim_speed: Option<f64>,
    /// Stop after this many frames (default: run until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    frames: u64,
    /// Sensor-clock time in ns of the replay's or simulation's t = 0 (default: now).
    #[arg(long)]
    clock_origin_ns: Option<u64>,
    /// A restart: continue after this frame index (the latest stair event
    /// before the restart; passed by `dimrad run`).
    #[arg(long, requires = "resume_seen_ns")]
    resume_after_frame: Option<u64>,
    /// CLOCK_MONOTONIC ns when that event was seen.
    #[arg(long, requires = "resume_after_frame")]
    resume_seen_ns: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    ipc: IpcOverrides,
}

/// The reader's settings (the settings file, then the options), its IPC
/// and real-time settings.
fn settings(args: &Args) -> anyhow::Result<(RadarReaderSettings, IpcSettings, RealtimeSettings)> {
    let loaded = args.config.load()?;
    let mut reader = loaded.settings.radar_reader.clone();
    let ipc = loaded.settings.ipc.resolve(&args.ipc);
    let realtime = loaded
        .settings
        .realtime_settings(RealtimeService::RadarReader)?;
    if let Some(source) = args.source {
        reader.source = source;
    }
    if let Some(path) = &args.radar_cfg {
        reader.radar_cfg = path.clone();
    }
    if let Some(path) = &args.cli_port {
        reader.uart.cli_port = path.clone();
    }
    if let Some(path) = &args.data_port {
        reader.uart.data_port = path.clone();
    }
    if let Some(ms) = args.reply_timeout_ms {
        reader.uart.reply_timeout_ms = ms;
    }
    if let Some(ms) = args.data_timeout_ms {
        reader.uart.data_timeout_ms = ms;
    }
    if let Some(bind) = args.dca_bind {
        reader.dca1000.bind = bind;
    }
    if let Some(source) = args.dca_source {
        reader.dca1000.source = source;
    }
    if let Some(path) = &args.recording {
        reader.replay.recording = path.clone();
    }
    if let Some(file) = args.replay_file {
        reader.replay.file = file;
    }
    if args.no_pace {
        reader.replay.pace = false;
        reader.sim.pace = false;
    }
    if let Some(speed) = args.sim_speed {
        reader.sim.speed = speed;
    }
    if let Some(seed) = args.sim_seed {
        reader.sim.seed = seed;
    }
    Ok((reader, ipc, realtime))
}

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(real_main)
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let (reader, ipc, realtime) = settings(&args)?;
    set_up(RealtimeService::RadarReader, &realtime);
    let options = RunOptions {
        ipc,
        shutdown: Shutdown::install()?,
        max_frames: args.frames,
        clock_origin_ns: args.clock_origin_ns,
        resume: args
            .resume_after_frame
            .zip(args.resume_seen_ns)
            .map(|(after_frame, seen_ns)| ResumePoint {
                after_frame,
                seen_ns,
            }),
    };
    let summary = run(&reader, &options).context("radar reader stopped")?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
