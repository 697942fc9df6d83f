//! One module per subcommand; each parses its own arguments and writes its
//! own output.

use std::io::Write;

use clap::Subcommand;

mod adc;
mod cfg;
mod common;
mod sim;
mod tlv;

/// The subcommands of `dimrad`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the radar parameters a TI mmWave .cfg implies (range and
    /// velocity resolution, maximum range, virtual antennas, ...).
    Cfg(cfg::CfgArgs),
    /// Decode a UART data-port capture (uart.dat): one line per frame and a
    /// summary of what was skipped.
    Tlv(tlv::TlvArgs),
    /// Per-frame statistics of a DCA1000 raw capture (adc_data.bin):
    /// per-channel RMS, clipped samples, partial frames.
    Adc(adc::AdcArgs),
    /// Simulate recordings or datasets (radar raw ADC, IMU, ground truth).
    Sim(sim::SimArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            Self::Cfg(args) => cfg::run(args, out, err),
            Self::Tlv(args) => tlv::run(args, out, err),
            Self::Adc(args) => adc::run(args, out, err),
            Self::Sim(args) => sim::run(args, out, err),
        }
    }
}
