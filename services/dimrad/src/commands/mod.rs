//! One module per subcommand; each parses its own arguments and writes its
//! own output.

use std::io::Write;

use clap::Subcommand;

mod dsp;
mod tlv;

/// The subcommands of `dimrad`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the DSP chain on a recording's adc_data.bin: targets per frame.
    Dsp(dsp::DspArgs),
    /// Decode a UART data-port capture (uart.dat): one line per frame and a
    /// summary of what was skipped.
    Tlv(tlv::TlvArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            Self::Dsp(args) => dsp::run(args, out, err),
            Self::Tlv(args) => tlv::run(args, out, err),
        }
    }
}
