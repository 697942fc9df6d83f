//! A simulated approach written as a recording directory (conventions
//! §3.5): `radar.cfg`, `adc_data.bin`, `imu.csv`, `meta.toml`, plus the
//! simulator's own `truth.jsonl` (one line per radar frame) and `sim.toml`
//! (the parameters and seed that reproduce it).
//!
//! ```no_run
//! use dimrad_sim::params::SimParams;
//! use dimrad_sim::recording::write_recording;
//! use dimrad_sim::simulation::DEFAULT_CFG;
//!
//! let summary = write_recording("out/approach".as_ref(), DEFAULT_CFG, &SimParams::default(), 1)?;
//! println!("{} frames, {} IMU samples", summary.frames, summary.imu_samples);
//! # Ok::<(), dimrad_sim::recording::RecordingError>(())
//! ```

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

use dimrad_core::dca1000::{AdcFileWriter, AdcWriteError};
use dimrad_recording::imu_csv::{write_imu_csv_header, write_imu_csv_sample};
use dimrad_recording::{
    RecordingMeta, TruthDimensions, ADC_DATA_FILE, IMU_CSV_FILE, META_FILE, RADAR_CFG_FILE,
};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::params::SimParams;
use crate::simulation::{Simulation, SimulationError};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The simulation could not be set up.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// A file could not be created or written.
    #[error("writing the recording failed: {0}")]
    Io(#[from] io::Error),
    /// The raw ADC frames could not be written.
    #[error(transparent)]
    Adc(#[from] AdcWriteError),
    /// A JSON line could not be serialised.
    #[error("serialising the ground truth failed: {0}")]
    Json(#[from] serde_json::Error),
    /// A TOML file could not be serialised.
    #[error("serialising TOML failed: {0}")]
    Toml(#[from] toml::ser::Error),
}

/// What a written recording holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordingSummary {
    /// Radar frames.
    pub frames: u32,
    /// IMU samples.
    pub imu_samples: u64,
    /// I/Q values clipped by the ADC, over all frames.
    pub clipped_values: u64,
}

/// The sinks a simulated recording streams into.
#[derive(Debug)]
pub struct RecordingSinks<A, I, T> {
    /// `adc_data.bin`.
    pub adc: A,
    /// `imu.csv`.
    pub imu: I,
    /// `truth.jsonl`.
    pub truth: T,
}

/// Runs `simulation` to its end, frame by frame, writing the raw ADC frames,
/// the IMU samples up to the end of the last frame and the truth lines.
pub fn stream_recording<A: Write, I: Write, T: Write>(
    simulation: &mut Simulation,
    sinks: RecordingSinks<A, I, T>,
) -> Result<RecordingSummary, RecordingError> {
    let RecordingSinks {
        adc,
        mut imu,
        mut truth,
    } = sinks;
    let mut cube = simulation.new_cube();
    let mut adc = AdcFileWriter::new(adc, cube.layout());
    let mut summary = RecordingSummary::default();
    let frame_period_s = simulation.frame_period_s();
    write_imu_csv_header(&mut imu)?;
    while let Some(frame) = simulation.next_frame(&mut cube) {
        adc.write_frame(&cube)?;
        serde_json::to_writer(&mut truth, &frame)?;
        truth.write_all(b"\n")?;
        summary.frames += 1;
        summary.clipped_values += frame.clipped_values;
        // The IMU samples of [frame start, next frame start); the margin keeps
        // a sample that falls on the boundary (in exact arithmetic) out.
        let frame_end_s = frame.t_s + frame_period_s - 1e-9;
        while simulation.next_imu_t_s() < frame_end_s {
            write_imu_csv_sample(&mut imu, &simulation.next_imu_sample())?;
            summary.imu_samples += 1;
        }
    }
    adc.into_inner().flush()?;
    imu.flush()?;
    truth.flush()?;
    Ok(summary)
}

/// The file of a simulated recording that generates it again.
pub const SIM_FILE: &str = "sim.toml";

/// `sim.toml`: everything needed to generate the recording again (`dimrad
/// sim recording --params DIR/sim.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The seed of every random draw, as a decimal string: a u64 may exceed
    /// TOML's integers (signed 64-bit).
    #[serde(serialize_with = "seed_to_string", deserialize_with = "seed_from_toml")]
    pub seed: u64,
    /// Every parameter of the simulation.
    pub params: SimParams,
}

fn seed_to_string<S: Serializer>(seed: &u64, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(&seed.to_string())
}

/// A seed as written (a decimal string) or as a TOML integer (below 2⁶³).
fn seed_from_toml<'de, D: Deserializer<'de>>(deserializer: D) -> Result<u64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Seed {
        Text(String),
        Integer(u64),
    }
    match Seed::deserialize(deserializer)? {
        Seed::Integer(seed) => Ok(seed),
        Seed::Text(text) => text.parse().map_err(|_| {
            serde::de::Error::custom(format!(
                "seed = {text:?}: expected a whole number from 0 to {}",
                u64::MAX
            ))
        }),
    }
}

/// Writes the recording of `params` with the radar of `cfg_text` and
/// randomness from `seed` into `dir` (created if missing; existing files of
/// the same names are replaced).
pub fn write_recording(
    dir: &Path,
    cfg_text: &str,
    params: &SimParams,
    seed: u64,
) -> Result<RecordingSummary, RecordingError> {
    let mut simulation = Simulation::new(
        cfg_text,
        &dir.join(RADAR_CFG_FILE).display().to_string(),
        params,
        seed,
    )?;
    fs::create_dir_all(dir)?;
    fs::write(dir.join(RADAR_CFG_FILE), cfg_text)?;
    // To 0.1 mm: metres to centimetres without binary noise (0.28 m → 28.0).
    let cm = |m: f64| (m * 1e4).round() / 100.0;
    let meta = RecordingMeta {
        mount_height_cm: cm(params.walker.mount_height_m),
        mount_tilt_deg: params.walker.mount_tilt_deg,
        truth: params.stairs.is_staircase().then(|| TruthDimensions {
            depth_cm: cm(params.stairs.depth_m),
            height_cm: cm(params.stairs.height_m),
        }),
    };
    fs::write(dir.join(META_FILE), meta.to_toml())?;
    let provenance = Provenance {
        seed,
        params: params.clone(),
    };
    fs::write(dir.join(SIM_FILE), toml::to_string(&provenance)?)?;
    let create = |name: &str| -> io::Result<BufWriter<File>> {
        Ok(BufWriter::new(File::create(dir.join(name))?))
    };
    stream_recording(
        &mut simulation,
        RecordingSinks {
            adc: create(ADC_DATA_FILE)?,
            imu: create(IMU_CSV_FILE)?,
            truth: create("truth.jsonl")?,
        },
    )
}
