//! The radar reader process (`dimrad-radar-reader`): reads one radar
//! source and publishes its frames over iceoryx2 (docs/sensors.md).
//!
//! - [`settings`]: the `[radar_reader]` section of `config/dimrad.toml`.
//! - [`run`]: the reader's main loop for the chosen source, until
//!   SIGINT/SIGTERM (or the end of a replay), returning a [`RunSummary`].
//!
//! Sources: `uart` (IWR1642 CLI handshake, then TLV point clouds), `dca1000`
//! (raw-mode UDP reassembled into raw cubes), `replay` (a recording's
//! `adc_data.bin` or `uart.dat`, paced at the frame period), `sim` (the
//! simulator of `[sim]`, live: raw cubes synthesized into shared memory at
//! the frame period, the default, so that a machine without a radar runs
//! the whole system; only in a build with the cargo feature `sim`, on by
//! default). A live device
//! that disappears is reconnected with backoff and configured again; the
//! process only stops on a signal, a configuration the device rejects, or a
//! device that never answers.

pub mod cli;
mod common;
mod dca1000;
mod frames;
mod replay;
pub use dimrad_settings::radar_reader as settings;
#[cfg(feature = "sim")]
mod sim;
mod uart;

use dimrad_ipc::Ipc;

pub use common::{HandshakeError, ReaderError, ResumePoint, RunOptions, RunSummary, WARMUP_FRAMES};
use dimrad_settings::radar_cfg::read_radar_cfg;
pub use settings::{RadarReaderSettings, SourceChoice};

/// The iceoryx2 node name of the reader.
pub const NODE_NAME: &str = "dimrad-radar-reader";

/// Runs the reader until shutdown, the frame limit, or the end of a replay.
pub fn run(
    settings: &RadarReaderSettings,
    options: &RunOptions,
) -> Result<RunSummary, ReaderError> {
    let ipc = Ipc::open_exclusive(&options.ipc, NODE_NAME)?;
    let mut summary = RunSummary::default();
    match settings.source {
        SourceChoice::Uart => {
            let radar = read_radar_cfg(&settings.radar_cfg)?;
            uart::run(&ipc, &radar, settings, options, &mut summary)?;
        }
        SourceChoice::Dca1000 => {
            let radar = read_radar_cfg(&settings.radar_cfg)?;
            let layout = radar
                .raw_frame_layout()
                .map_err(|error| ReaderError::RawLayout {
                    path: settings.radar_cfg.clone(),
                    source: error,
                })?;
            dca1000::run(&ipc, &radar, layout, settings, options, &mut summary)?;
        }
        SourceChoice::Replay => {
            replay::run(&ipc, settings, options, &mut summary)?;
        }
        #[cfg(feature = "sim")]
        SourceChoice::Sim => {
            let linger_for = std::time::Duration::from_millis(settings.replay.linger_ms);
            sim::run(&ipc, &settings.sim, linger_for, options, &mut summary)?;
        }
        #[cfg(not(feature = "sim"))]
        SourceChoice::Sim => return Err(ReaderError::SimNotBuilt),
    }
    Ok(summary)
}
