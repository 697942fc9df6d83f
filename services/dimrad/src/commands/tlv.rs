//! `dimrad tlv FILE [--json]`: decodes a UART capture frame by frame
//! (conventions §4.2).

use std::fs::File;
use std::io::{Read, Write};
use std::path::PathBuf;

use anyhow::Context;
use dimrad_core::geometry::BoardOrientation;
use dimrad_core::tlv::{DecoderLimits, DecoderStats, TlvStreamDecoder, UartFrame};
use serde::Serialize;
use serde_json::json;

/// Largest `--max-packet-bytes`: 16 MiB (a packet is buffered whole).
const MAX_PACKET_BYTES: u64 = 16 << 20;

/// Arguments of `dimrad tlv`.
#[derive(Debug, clap::Args)]
pub struct TlvArgs {
    /// The capture: the raw byte stream of the demo's data port (uart.dat).
    pub file: PathBuf,
    /// One JSON object per frame and a summary line (JSON Lines).
    #[arg(long)]
    pub json: bool,
    /// The longest packet accepted, in bytes; longer ones count as errors.
    #[arg(long, default_value_t = DecoderLimits::default().max_packet_bytes,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(40..=MAX_PACKET_BYTES))]
    pub max_packet_bytes: usize,
    /// The board is mounted with the chip's +x pointing down (flips the
    /// sign of the angle in the human-readable output).
    #[arg(long)]
    pub chip_x_down: bool,
}

/// Runs `dimrad tlv`.
pub fn run(args: &TlvArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let mut file =
        File::open(&args.file).with_context(|| format!("cannot open {}", args.file.display()))?;
    let mut decoder = TlvStreamDecoder::new(DecoderLimits {
        max_packet_bytes: args.max_packet_bytes,
        ..DecoderLimits::default()
    });
    let orientation = if args.chip_x_down {
        BoardOrientation::ChipXDown
    } else {
        BoardOrientation::ChipXUp
    };
    let mut chunk = vec![0u8; 64 * 1024];
    let mut write_result: std::io::Result<()> = Ok(());
    loop {
        let read = match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(read) => read,
            Err(error) if error.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(error) => {
                return Err(error).with_context(|| format!("cannot read {}", args.file.display()))
            }
        };
        decoder.push(&chunk[..read], |frame| {
            if write_result.is_ok() {
                write_result = if args.json {
                    frame_json(frame)
                        .map_err(std::io::Error::from)
                        .and_then(|line| writeln!(out, "{line}"))
                } else {
                    writeln!(out, "{}", frame_line(frame, orientation))
                };
            }
        });
        std::mem::replace(&mut write_result, Ok(()))?;
    }
    let stats = decoder.finish();
    if args.json {
        writeln!(out, "{}", summary_json(&stats))?;
    } else {
        writeln!(out, "{}", summary_line(&stats))?;
    }
    if stats.frames == 0 {
        writeln!(
            err,
            "warning: {}: no complete frame found in {} bytes",
            args.file.display(),
            stats.bytes_in
        )?;
    }
    Ok(())
}

/// One line of `dimrad tlv --json` (conventions §4.2).
#[derive(Serialize)]
struct FrameJson<'a> {
    frame_number: u32,
    version: String,
    platform: String,
    tlv_types: &'a [u32],
    points: Vec<PointJson>,
}

/// A point in the chip's own frame: metres and m/s (`v` is null for SDK 2.x,
/// which reports a Doppler index instead).
#[derive(Serialize)]
struct PointJson {
    x: f32,
    y: f32,
    z: f32,
    v: Option<f32>,
}

fn frame_json(frame: &UartFrame) -> serde_json::Result<String> {
    serde_json::to_string(&FrameJson {
        frame_number: frame.header.frame_number,
        version: frame.header.version.to_string(),
        platform: format!("{:#x}", frame.header.platform),
        tlv_types: &frame.tlv_types,
        points: frame
            .points
            .iter()
            .map(|point| PointJson {
                x: point.x_m,
                y: point.y_m,
                z: point.z_m,
                v: point.velocity_mps,
            })
            .collect(),
    })
}

fn frame_line(frame: &UartFrame, orientation: BoardOrientation) -> String {
    let header = &frame.header;
    let nearest = frame
        .points
        .iter()
        .map(|point| point.polar(orientation))
        .min_by(|a, b| a.range_m.total_cmp(&b.range_m))
        .map(|target| {
            format!(
                "  nearest {:.2} m at {:+.1}°",
                target.range_m,
                target.angle_rad.to_degrees()
            )
        })
        .unwrap_or_default();
    format!(
        "frame {:>8}  sdk {}  {:#x}  {:>5} bytes  tlv {:?}  {:>3} points{}",
        header.frame_number,
        header.version,
        header.platform,
        header.total_packet_len,
        frame.tlv_types,
        frame.points.len(),
        nearest
    )
}

fn summary_json(stats: &DecoderStats) -> serde_json::Value {
    json!({"summary": {
        "frames": stats.frames,
        "skipped_bytes": stats.skipped_bytes,
        "errors": stats.malformed_frames,
        "truncated_frames": stats.truncated_frames,
        "bytes": stats.bytes_in,
        "points_dropped": stats.points_dropped,
    }})
}

fn summary_line(stats: &DecoderStats) -> String {
    let last_error = stats
        .last_malformed
        .map(|reason| format!(" (last: {reason})"))
        .unwrap_or_default();
    format!(
        "{} frames in {} bytes; {} bytes skipped; {} malformed frames{}; {} truncated at the end",
        stats.frames,
        stats.bytes_in,
        stats.skipped_bytes,
        stats.malformed_frames,
        last_error,
        stats.truncated_frames
    )
}
