//! One module per subcommand; each parses its own arguments and writes its
//! own output.

use std::io::Write;

use clap::Subcommand;

mod sim;
mod tlv;

/// The subcommands of `dimrad`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Decode a UART data-port capture (uart.dat): one line per frame and a
    /// summary of what was skipped.
    Tlv(tlv::TlvArgs),
    /// Simulate recordings or datasets (radar raw ADC, IMU, ground truth).
    Sim(sim::SimArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            Self::Tlv(args) => tlv::run(args, out, err),
            Self::Sim(args) => sim::run(args, out, err),
        }
    }
}
