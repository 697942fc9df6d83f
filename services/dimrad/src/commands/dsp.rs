//! `dimrad dsp RECORDING [--json] [--config dimrad.toml]`: runs the DSP chain
//! on a recording's raw ADC capture, frame by frame, and prints each frame's
//! stationary targets (conventions §4.4).

use std::fs::File;
use std::io::{BufReader, Write};
use std::path::PathBuf;

use anyhow::Context;
use dimrad_client::view::TargetJson;
use dimrad_core::dca1000::{AdcFileReader, RawCube};
use dimrad_dsp::{DspChain, TargetList};
use dimrad_settings::radar_cfg::read_radar_cfg;
use serde::Serialize;

use super::common::load_settings;

/// Arguments of `dimrad dsp`.
#[derive(Debug, clap::Args)]
pub struct DspArgs {
    /// The recording directory: radar.cfg and adc_data.bin.
    pub recording: PathBuf,
    /// One JSON object per frame (JSON Lines).
    #[arg(long)]
    pub json: bool,
    /// Settings file (dimrad.toml) whose [dsp] section configures the chain
    /// (read whole and checked); default: config/dimrad.toml if it exists,
    /// else the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs `dimrad dsp`.
pub fn run(args: &DspArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let dsp_config = load_settings(args.config.as_deref())?.dsp;
    let cfg_path = args.recording.join("radar.cfg");
    let radar = read_radar_cfg(&cfg_path)?;
    let layout = radar
        .raw_frame_layout()
        .with_context(|| format!("{}: no raw ADC layout", cfg_path.display()))?;
    let mut chain = DspChain::new(&radar, &dsp_config)
        .with_context(|| format!("cannot build the DSP chain for {}", cfg_path.display()))?;

    let adc_path = args.recording.join("adc_data.bin");
    let file =
        File::open(&adc_path).with_context(|| format!("cannot open {}", adc_path.display()))?;
    let mut reader =
        AdcFileReader::new(BufReader::new(file), layout, radar.derived().frame_period_s);
    let mut cube = RawCube::new(layout);
    while let Some(frame) = reader
        .next_frame(&mut cube)
        .with_context(|| format!("cannot read {}", adc_path.display()))?
    {
        let targets = chain.process(cube.view(), None);
        if args.json {
            writeln!(out, "{}", frame_json(frame.index, targets)?)?;
        } else {
            write_frame_table(out, frame.index, frame.t_s, targets)?;
        }
    }
    if reader.trailing_partial_bytes() > 0 {
        writeln!(
            err,
            "warning: {}: trailing partial frame of {} bytes ignored ({} bytes per frame)",
            adc_path.display(),
            reader.trailing_partial_bytes(),
            layout.frame_bytes()
        )?;
    }
    Ok(())
}

/// One line of conventions §4.4, keys in the documented order.
#[derive(Serialize)]
struct FrameJson {
    frame: u64,
    targets: Vec<TargetJson>,
}

/// `{"frame": 0, "targets": [{"range_m", "angle_deg", "power_db",
/// "snr_db"}]}`, strongest first.
fn frame_json(index: u64, targets: &TargetList) -> serde_json::Result<String> {
    serde_json::to_string(&FrameJson {
        frame: index,
        targets: targets
            .iter()
            .map(|target| {
                TargetJson::new(
                    target.range_m,
                    target.angle_rad,
                    target.power_db,
                    target.snr_db,
                )
            })
            .collect(),
    })
}

fn write_frame_table(
    out: &mut dyn Write,
    index: u64,
    t_s: f64,
    targets: &TargetList,
) -> std::io::Result<()> {
    write!(
        out,
        "frame {index} at {t_s:.3} s: {} targets",
        targets.len()
    )?;
    if targets.dropped() > 0 {
        write!(out, " ({} more did not fit the list)", targets.dropped())?;
    }
    writeln!(out)?;
    for target in targets {
        writeln!(
            out,
            "  range {:6.3} m  angle {:+6.1}°  power {:6.1} dB  SNR {:5.1} dB",
            target.range_m,
            target.angle_rad.to_degrees(),
            target.power_db,
            target.snr_db
        )?;
    }
    Ok(())
}
