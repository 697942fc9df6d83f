//! `dimrad cfg FILE [--json]`: the radar parameters a TI `.cfg` implies
//! (conventions §4.3).

use std::io::Write;
use std::path::PathBuf;

use super::common::warn_about_config;
use dimrad_settings::radar_cfg::read_radar_cfg;

/// Arguments of `dimrad cfg`.
#[derive(Debug, clap::Args)]
pub struct CfgArgs {
    /// The TI mmWave CLI configuration file.
    pub file: PathBuf,
    /// Print one JSON object with SI values instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `dimrad cfg`.
pub fn run(args: &CfgArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let config = read_radar_cfg(&args.file)?;
    warn_about_config(&args.file, &config, err)?;
    let derived = config.derived();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&derived)?)?;
        return Ok(());
    }
    let rows: [(&str, String); 16] = [
        (
            "sweep",
            format!(
                "{:.3}–{:.3} GHz",
                derived.start_frequency_hz / 1e9,
                derived.sweep_end_frequency_hz / 1e9
            ),
        ),
        (
            "slope",
            format!("{:.2} MHz/µs", derived.slope_hz_per_s / 1e12),
        ),
        (
            "sample rate",
            format!("{:.3} Msps", derived.sample_rate_hz / 1e6),
        ),
        ("samples per chirp", derived.samples_per_chirp.to_string()),
        (
            "sampled bandwidth",
            format!("{:.2} GHz", derived.sampled_bandwidth_hz / 1e9),
        ),
        (
            "range resolution",
            format!("{:.2} cm", derived.range_resolution_m * 100.0),
        ),
        ("maximum range", format!("{:.1} m", derived.max_range_m)),
        (
            "chirp period",
            format!("{:.1} µs", derived.chirp_period_s * 1e6),
        ),
        (
            "TX × RX",
            format!("{} × {}", derived.tx_channels, derived.rx_channels),
        ),
        ("virtual antennas", derived.virtual_antennas.to_string()),
        ("loops", derived.loops.to_string()),
        ("chirps per frame", derived.chirps_per_frame.to_string()),
        (
            "frame period",
            format!(
                "{:.1} ms ({:.1} Hz)",
                derived.frame_period_s * 1e3,
                1.0 / derived.frame_period_s
            ),
        ),
        (
            "velocity resolution",
            format!(
                "{:.1} m/s (paper formula), {:.2} m/s (TDM, max ±{:.2} m/s)",
                derived.velocity_resolution_paper_mps,
                derived.velocity_resolution_tdm_mps,
                derived.max_velocity_tdm_mps
            ),
        ),
        (
            "angular resolution",
            format!("{:.1}° (1.78/N_A)", derived.angular_resolution_deg),
        ),
        (
            "raw frame",
            format!(
                "{} bytes ({:.0} kB/s)",
                derived.raw_frame_bytes,
                derived.raw_frame_bytes as f64 / derived.frame_period_s / 1e3
            ),
        ),
    ];
    writeln!(out, "{}", args.file.display())?;
    for (name, value) in rows {
        writeln!(out, "  {name:<22}{value}")?;
    }
    Ok(())
}
