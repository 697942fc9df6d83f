//! `dimrad adc FILE --cfg CFG [--json]`: per-frame statistics of a DCA1000
//! raw capture (adc_data.bin), read one frame at a time.

use std::fs::File;
use std::io::{BufReader, Write};
use std::path::PathBuf;

use anyhow::Context;
use dimrad_core::dca1000::{AdcFileReader, RawCube};
use serde_json::json;

use super::common::warn_about_config;
use dimrad_settings::radar_cfg::read_radar_cfg;

/// Arguments of `dimrad adc`.
#[derive(Debug, clap::Args)]
pub struct AdcArgs {
    /// The raw capture (adc_data.bin, conventions §3.2).
    pub file: PathBuf,
    /// The radar configuration the capture was made with.
    #[arg(long)]
    pub cfg: PathBuf,
    /// One JSON object per frame and a summary line (JSON Lines).
    #[arg(long)]
    pub json: bool,
}

/// Statistics of one frame.
struct FrameLevels {
    /// RMS magnitude per virtual channel k, ADC counts.
    rms_per_channel: Vec<f64>,
    /// I or Q values at the int16 limits.
    clipped_samples: u64,
}

fn frame_levels(cube: &RawCube) -> FrameLevels {
    let layout = cube.layout();
    let rms_per_channel = (0..layout.virtual_channels())
        .map(|k| {
            let (sum_sq, count) = (0..layout.loops())
                .flat_map(|loop_index| cube.virtual_channel(loop_index, k))
                .fold((0.0, 0usize), |(sum, count), sample| {
                    let (re, im) = (f64::from(sample.re), f64::from(sample.im));
                    (sum + re * re + im * im, count + 1)
                });
            (sum_sq / count as f64).sqrt()
        })
        .collect();
    let at_limit = |value: i16| value == i16::MAX || value == i16::MIN;
    let clipped_samples = cube
        .as_slice()
        .iter()
        .map(|sample| u64::from(at_limit(sample.re)) + u64::from(at_limit(sample.im)))
        .sum();
    FrameLevels {
        rms_per_channel,
        clipped_samples,
    }
}

/// Runs `dimrad adc`.
pub fn run(args: &AdcArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let config = read_radar_cfg(&args.cfg)?;
    warn_about_config(&args.cfg, &config, err)?;
    let layout = config
        .raw_frame_layout()
        .with_context(|| format!("{}: no raw ADC capture possible", args.cfg.display()))?;
    let file =
        File::open(&args.file).with_context(|| format!("cannot open {}", args.file.display()))?;
    let mut reader = AdcFileReader::new(
        BufReader::new(file),
        layout,
        config.derived().frame_period_s,
    );
    let mut cube = RawCube::new(layout);
    let mut rms_sums = vec![0.0; layout.virtual_channels()];
    let mut clipped_total = 0u64;
    while let Some(frame) = reader
        .next_frame(&mut cube)
        .with_context(|| format!("cannot read {}", args.file.display()))?
    {
        let levels = frame_levels(&cube);
        for (sum, rms) in rms_sums.iter_mut().zip(&levels.rms_per_channel) {
            *sum += rms;
        }
        clipped_total += levels.clipped_samples;
        if args.json {
            let line = json!({
                "frame": frame.index, "t_s": frame.t_s, "complete": true,
                "rms_per_channel": levels.rms_per_channel,
                "clipped_samples": levels.clipped_samples,
            });
            writeln!(out, "{line}")?;
        } else {
            let rms: Vec<String> = levels
                .rms_per_channel
                .iter()
                .map(|rms| format!("{rms:7.1}"))
                .collect();
            writeln!(
                out,
                "frame {:>6}  t {:>8.3} s  complete  rms [{}]  clipped {}",
                frame.index,
                frame.t_s,
                rms.join(" "),
                levels.clipped_samples
            )?;
        }
    }
    let frames = reader.frames_read();
    let partial_bytes = reader.trailing_partial_bytes();
    if partial_bytes > 0 {
        writeln!(
            err,
            "warning: {}: trailing partial frame of {partial_bytes} bytes (a frame is {}) ignored",
            args.file.display(),
            layout.frame_bytes()
        )?;
    }
    let mean_rms: Vec<f64> = rms_sums
        .iter()
        .map(|sum| if frames > 0 { sum / frames as f64 } else { 0.0 })
        .collect();
    if args.json {
        let summary = json!({"summary": {
            "frames": frames, "complete_frames": frames,
            "partial_frames": u64::from(partial_bytes > 0),
            "partial_frame_bytes": partial_bytes,
            "clipped_samples": clipped_total,
            "mean_rms_per_channel": mean_rms,
        }});
        writeln!(out, "{summary}")?;
    } else {
        let rms: Vec<String> = mean_rms.iter().map(|rms| format!("{rms:.1}")).collect();
        writeln!(
            out,
            "{frames} complete frames ({layout}), {} partial; clipped samples {clipped_total}; mean rms per virtual channel [{}]",
            u64::from(partial_bytes > 0),
            rms.join(", ")
        )?;
    }
    Ok(())
}
