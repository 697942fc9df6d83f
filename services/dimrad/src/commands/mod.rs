//! One module per subcommand; each parses its own arguments and writes its
//! own output.

use std::io::Write;

use clap::Subcommand;

mod adc;
mod bench;
mod cfg;
mod common;
mod dsp;
mod eval;
pub(crate) mod ipc_args;
mod layout;
mod monitor;
pub(crate) mod plot;
mod record;
mod replay;
mod run;
mod sim;
mod sim_device;
mod tlv;
mod train;

/// The subcommands of `dimrad`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the radar parameters a TI mmWave .cfg implies (range and
    /// velocity resolution, maximum range, virtual antennas, ...).
    Cfg(cfg::CfgArgs),
    /// Run the DSP chain on a recording's adc_data.bin: targets per frame.
    Dsp(dsp::DspArgs),
    /// Decode a UART data-port capture (uart.dat): one line per frame and a
    /// summary of what was skipped.
    Tlv(tlv::TlvArgs),
    /// Per-frame statistics of a DCA1000 raw capture (adc_data.bin):
    /// per-channel RMS, clipped samples, partial frames.
    Adc(adc::AdcArgs),
    /// Run the whole chain on one recording: targets, inclination, initial,
    /// enhanced and fused depth and height per frame.
    Replay(replay::ReplayArgs),
    /// Train the enhancement network on a dataset of recordings.
    Train(train::TrainArgs),
    /// Score a dataset: MAE, RMSE and ±σ of initial, enhanced and fused
    /// depth and height (the paper's Table II), coverage, histograms.
    Eval(eval::EvalArgs),
    /// Simulate recordings or datasets (radar raw ADC, IMU, ground truth).
    Sim(sim::SimArgs),
    /// Start the whole system (readers, DSP worker, deadline monitor),
    /// supervise it and show the stair events live.
    Run(run::RunArgs),
    /// Record the running system's sensors (raw cubes, IMU) and stair
    /// events as a recording directory; or label a recording (--label).
    Record(record::RecordArgs),
    /// Show the running system's stair events: a live table, or JSON lines.
    Monitor(monitor::MonitorArgs),
    /// Benchmarks of the running system (`dimrad bench latency`): launches
    /// `dimrad-bench` with the arguments that follow.
    Bench(bench::BenchArgs),
    /// Print the memory layout of the stair event as JSON (for consumers in
    /// other languages).
    Layout(layout::LayoutArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            Self::Cfg(args) => cfg::run(args, out, err),
            Self::Dsp(args) => dsp::run(args, out, err),
            Self::Tlv(args) => tlv::run(args, out, err),
            Self::Adc(args) => adc::run(args, out, err),
            Self::Sim(args) => sim::run(args, out, err),
            Self::Replay(args) => replay::run(args, out, err),
            Self::Train(args) => train::run(args, out, err),
            Self::Eval(args) => eval::run(args, out, err),
            Self::Run(args) => run::run(args, out, err),
            Self::Monitor(args) => monitor::run(args, out, err),
            Self::Record(args) => record::run(args, out, err),
            Self::Layout(args) => layout::run(args, out),
            Self::Bench(args) => bench::run(args, out),
        }
    }
}
