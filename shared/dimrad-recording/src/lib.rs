//! The recording directory of one approach toward one staircase
//! (conventions §3.5), as the simulator writes it, `dimrad record` will
//! write it, and every offline tool reads it:
//!
//! - `radar.cfg`: the radar configuration in use;
//! - `adc_data.bin` (raw ADC, DCA1000) and/or `uart.dat` (UART TLV stream);
//! - `imu.csv`: IMU samples on the radar frames' clock ([`imu_csv`]);
//! - `meta.toml`: mount height and tilt, and optionally the staircase's
//!   measured dimensions ([`RecordingMeta`]);
//! - `events.jsonl` (recordings of the running system only): the stair
//!   events of the live run, with their latencies, one JSON object a line;
//! - `worker_state.bin` (recordings of the running system only): where the
//!   live chain was at the first frame ([`worker_state`]).
//!
//! [`writer::RecordingWriter`] writes a recording while the sensors run.
//!
//! A dataset is a directory whose subdirectories (at any depth) are
//! recordings ([`find_recordings`]).
//!
//! ```
//! use dimrad_recording::RecordingMeta;
//!
//! let meta = RecordingMeta::parse(
//!     "mount_height_cm = 45.0\n[truth]\ndepth_cm = 30.0\nheight_cm = 16.0\n",
//!     "meta.toml",
//! )?;
//! assert_eq!(meta.mount_tilt_deg, -20.0);
//! assert_eq!(meta.truth.unwrap().depth_cm, 30.0);
//! # Ok::<(), dimrad_recording::RecordingError>(())
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod error;
pub mod imu_csv;
pub mod worker_state;
pub mod writer;

pub use error::RecordingError;

/// File name of the radar configuration in a recording.
pub const RADAR_CFG_FILE: &str = "radar.cfg";
/// File name of the raw ADC capture.
pub const ADC_DATA_FILE: &str = "adc_data.bin";
/// File name of the UART data-port capture.
pub const UART_DATA_FILE: &str = "uart.dat";
/// File name of the IMU log.
pub const IMU_CSV_FILE: &str = "imu.csv";
/// File name of the recording's metadata.
pub const META_FILE: &str = "meta.toml";
/// File name of the live run's stair events (JSON Lines).
pub const EVENTS_FILE: &str = "events.jsonl";

/// The staircase's measured dimensions (`[truth]` of `meta.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthDimensions {
    /// Step depth (going), cm.
    pub depth_cm: f64,
    /// Step height (rise), cm.
    pub height_cm: f64,
}

fn default_mount_tilt_deg() -> f64 {
    -20.0
}

/// `meta.toml`: how the sensors were mounted and, when known, the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingMeta {
    /// h_i: radar height above the ground with the tibia vertical, cm.
    pub mount_height_cm: f64,
    /// τ: boresight inclination with the tibia vertical, degrees.
    #[serde(default = "default_mount_tilt_deg")]
    pub mount_tilt_deg: f64,
    /// The staircase's measured dimensions, if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<TruthDimensions>,
}

impl RecordingMeta {
    /// Parses and checks `meta.toml`; `source` names the file in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, RecordingError> {
        let invalid = |message: String| RecordingError::Meta {
            file: source.to_string(),
            message,
        };
        let meta: Self = toml::from_str(text).map_err(|error| invalid(error.to_string()))?;
        if !(meta.mount_height_cm > 0.0 && meta.mount_height_cm <= 200.0) {
            return Err(invalid(format!(
                "mount_height_cm = {}: expected a height above 0 and at most 200 cm",
                meta.mount_height_cm
            )));
        }
        if !(-90.0..=90.0).contains(&meta.mount_tilt_deg) {
            return Err(invalid(format!(
                "mount_tilt_deg = {}: expected −90 to 90 degrees",
                meta.mount_tilt_deg
            )));
        }
        if let Some(truth) = meta.truth {
            if !(truth.depth_cm > 0.0 && truth.height_cm > 0.0) {
                return Err(invalid(format!(
                    "[truth] depth_cm = {}, height_cm = {}: expected positive dimensions",
                    truth.depth_cm, truth.height_cm
                )));
            }
        }
        Ok(meta)
    }

    /// The file's text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the metadata always serialises")
    }
}

/// What a recording directory holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The directory.
    pub dir: PathBuf,
    /// Its `meta.toml`.
    pub meta: RecordingMeta,
    /// The text of its `radar.cfg`.
    pub radar_cfg_text: String,
    /// `adc_data.bin`, when present.
    pub adc_data: Option<PathBuf>,
    /// `uart.dat`, when present.
    pub uart_data: Option<PathBuf>,
    /// `imu.csv`, when present.
    pub imu_csv: Option<PathBuf>,
    /// `worker_state.bin`, when present.
    pub worker_state: Option<PathBuf>,
}

impl Recording {
    /// Opens a recording: reads `meta.toml` and `radar.cfg` and notes which
    /// data files exist (at least one radar capture is required).
    pub fn open(dir: &Path) -> Result<Self, RecordingError> {
        let meta_path = dir.join(META_FILE);
        let meta_text =
            std::fs::read_to_string(&meta_path).map_err(RecordingError::io(&meta_path))?;
        let meta = RecordingMeta::parse(&meta_text, &meta_path.display().to_string())?;
        let cfg_path = dir.join(RADAR_CFG_FILE);
        let radar_cfg_text =
            std::fs::read_to_string(&cfg_path).map_err(RecordingError::io(&cfg_path))?;
        let existing = |name: &str| Some(dir.join(name)).filter(|path| path.is_file());
        let recording = Self {
            dir: dir.to_path_buf(),
            meta,
            radar_cfg_text,
            adc_data: existing(ADC_DATA_FILE),
            uart_data: existing(UART_DATA_FILE),
            imu_csv: existing(IMU_CSV_FILE),
            worker_state: existing(worker_state::WORKER_STATE_FILE),
        };
        if recording.adc_data.is_none() && recording.uart_data.is_none() {
            return Err(RecordingError::Missing {
                dir: dir.to_path_buf(),
                what: format!("no radar data: neither {ADC_DATA_FILE} nor {UART_DATA_FILE}"),
            });
        }
        Ok(recording)
    }

    /// Its `worker_state.bin`, read and checked, if it has one.
    pub fn read_worker_state(
        &self,
    ) -> Result<Option<worker_state::WorkerStateFile>, RecordingError> {
        self.worker_state
            .as_deref()
            .map(worker_state::WorkerStateFile::read)
            .transpose()
    }

    /// The path of `radar.cfg`, for error messages.
    pub fn radar_cfg_path(&self) -> PathBuf {
        self.dir.join(RADAR_CFG_FILE)
    }
}

/// The recordings of a dataset: every directory below `dataset` (at any
/// depth, `dataset` itself included) that holds a `meta.toml`, sorted by
/// path so that every run sees them in the same order.
pub fn find_recordings(dataset: &Path) -> Result<Vec<PathBuf>, RecordingError> {
    let mut found = Vec::new();
    let mut pending = vec![dataset.to_path_buf()];
    while let Some(dir) = pending.pop() {
        if dir.join(META_FILE).is_file() {
            found.push(dir.clone());
        }
        for entry in std::fs::read_dir(&dir).map_err(RecordingError::io(&dir))? {
            let path = entry.map_err(RecordingError::io(&dir))?.path();
            if path.is_dir() {
                pending.push(path);
            }
        }
    }
    found.sort();
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meta_errors_name_the_file_and_the_key() {
        let error =
            RecordingMeta::parse("mount_height_cm = \"tall\"\n", "r/meta.toml").unwrap_err();
        let text = error.to_string();
        assert!(text.starts_with("r/meta.toml: "), "{text}");
        assert!(text.contains("mount_height_cm"), "{text}");
        let error = RecordingMeta::parse("mount_height_cm = -4.0\n", "m.toml").unwrap_err();
        assert!(
            error.to_string().contains("expected a height above 0"),
            "{error}"
        );
        let error = RecordingMeta::parse("mount_hieght_cm = 45.0\n", "m.toml").unwrap_err();
        assert!(error.to_string().contains("unknown field"), "{error}");
        let error = RecordingMeta::parse("", "m.toml").unwrap_err();
        assert!(error.to_string().contains("mount_height_cm"), "{error}");
    }

    #[test]
    fn meta_roundtrips() {
        let meta = RecordingMeta {
            mount_height_cm: 44.5,
            mount_tilt_deg: -18.0,
            truth: Some(TruthDimensions {
                depth_cm: 28.0,
                height_cm: 17.5,
            }),
        };
        assert_eq!(
            RecordingMeta::parse(&meta.to_toml(), "m.toml").unwrap(),
            meta
        );
    }

    #[test]
    fn recordings_are_found_at_any_depth_in_order() {
        let dataset = tempfile::tempdir().unwrap();
        for dir in ["b/2", "a", "b/1/deep", "c-not-a-recording"] {
            std::fs::create_dir_all(dataset.path().join(dir)).unwrap();
        }
        for dir in ["b/2", "a", "b/1/deep"] {
            std::fs::write(
                dataset.path().join(dir).join(META_FILE),
                "mount_height_cm = 45.0\n",
            )
            .unwrap();
        }
        let found = find_recordings(dataset.path()).unwrap();
        let relative: Vec<_> = found
            .iter()
            .map(|p| {
                p.strip_prefix(dataset.path())
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .to_string()
            })
            .collect();
        assert_eq!(relative, ["a", "b/1/deep", "b/2"]);
    }

    #[test]
    fn a_recording_without_radar_data_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(META_FILE), "mount_height_cm = 45.0\n").unwrap();
        std::fs::write(dir.path().join(RADAR_CFG_FILE), "sensorStop\n").unwrap();
        let error = Recording::open(dir.path()).unwrap_err();
        assert!(error.to_string().contains("no radar data"), "{error}");
        std::fs::write(dir.path().join(UART_DATA_FILE), b"").unwrap();
        let recording = Recording::open(dir.path()).unwrap();
        assert!(recording.uart_data.is_some() && recording.imu_csv.is_none());
    }
}
