//! The arguments of `dimrad bench latency`.

use std::path::PathBuf;

use dimrad::system::IpcArgs;
use dimrad_ipc::Transport;
use dimrad_runtime::settings::transport_arg;

/// Most frames of one bench run (at 1 kHz, over 16 minutes).
pub const MAX_BENCH_FRAMES: u64 = 1_000_000;

/// How fast the simulated radar sends frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// At the radar's frame period.
    RealRate,
    /// As fast as the pipeline accepts frames: both simulated sensors
    /// paced 4, 8, 16, … times faster than real until frames are lost
    /// (unpaced, the IMU would outrun the radar and starve it of γ).
    FlatOut,
    /// Real rate, then flat out.
    Both,
}

/// Arguments of `dimrad bench latency`.
#[derive(Debug, clap::Args)]
pub struct LatencyArgs {
    /// The settings file and the iceoryx2 configuration (the bench uses
    /// its own service prefix, so it never meets a running system).
    #[command(flatten)]
    pub ipc: IpcArgs,
    /// Radar frames at the real rate and per reference stream (each
    /// flat-out step sends a fifth of them, at least 50).
    #[arg(long, default_value_t = 10_000,
          value_parser = clap::value_parser!(u64).range(2..=MAX_BENCH_FRAMES))]
    pub frames: u64,
    /// Which modes to run.
    #[arg(long, value_enum, default_value = "both")]
    pub mode: ModeArg,
    /// Load every core with a busy thread during the measurements.
    #[arg(long)]
    pub stress: bool,
    /// The DSP worker's wait strategy (overrides [dsp_worker]
    /// wait_strategy); several, comma-separated, run the real rate once
    /// per entry, side by side, in that order (a strategy may come again,
    /// to interleave; flat out and the 1 kHz references use the first).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub wait_strategy: Vec<dsp_worker::WaitStrategy>,
    /// The transports the real rate runs on, each once per wait strategy,
    /// side by side (default: shared-memory,unix-socket; flat out uses
    /// the first).
    #[arg(long, value_parser = transport_arg(), value_delimiter = ',')]
    pub transport: Vec<Transport>,
    /// Write the results as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw the latency distributions into this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Run the pipeline without the machine's stall probe (a SCHED_FIFO
    /// thread per CPU waking every millisecond, docs/latency.md "Machine
    /// stalls"), e.g. to see that the probe does not change the figures.
    #[arg(long)]
    pub no_stall_probe: bool,
    /// Also run the first real-rate run again with the bridge and one
    /// remote subscriber (`dimrad monitor --remote`, another process),
    /// side by side with the run without, and measure the bridge hop
    /// (event publication → that subscriber).
    #[arg(long)]
    pub bridge: bool,
    /// Where the bridge of the settings' `[bridge] zenoh_config` listens.
    #[arg(long, default_value = "tcp/127.0.0.1:7447", requires = "bridge")]
    pub bridge_endpoint: String,
}
