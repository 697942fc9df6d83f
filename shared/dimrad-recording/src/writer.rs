//! Writing a recording directory while the sensors run (`dimrad record`).
//!
//! [`RecordingWriter::create`] writes `radar.cfg` and `meta.toml` first, so
//! that the directory is a recording from its first frame on; then every
//! radar frame, IMU sample and event line is appended as one whole unit
//! with a single `write_all` on an unbuffered file. A process killed at any
//! moment (even by SIGKILL) therefore leaves at most one partial unit at the
//! end of a file, which the readers ignore (a trailing partial frame of
//! `adc_data.bin`) or report (a cut last line of `imu.csv`): the recording
//! is readable up to its last complete frame.
//!
//! Times: `adc_data.bin` has none (frame k of the file is at k · frame
//! period, conventions §3.2), so a frame the recorder never got is written
//! as a zero-filled frame ([`RecordingWriter::write_frame`] with a later
//! index) and every later frame keeps its time. `imu.csv` holds t_s on the
//! radar frames' clock: seconds since the first recorded frame.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use dimrad_core::dca1000::{AdcFileWriter, AdcWriteError, RawCube, RawFrameLayout};
use dimrad_core::imu::ImuSample;

use crate::imu_csv::{write_imu_csv_header, write_imu_csv_sample};
use crate::{
    RecordingError, RecordingMeta, TruthDimensions, ADC_DATA_FILE, EVENTS_FILE, IMU_CSV_FILE,
    META_FILE, RADAR_CFG_FILE,
};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordWriteError {
    /// A file could not be created or written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A raw frame could not be written.
    #[error("{}: {source}", path.display())]
    Adc {
        /// `adc_data.bin`.
        path: PathBuf,
        /// Why.
        source: AdcWriteError,
    },
    /// A frame came with an index below one already written.
    #[error("frame {index} arrived after frame {next} was due: frames must come in order")]
    OutOfOrder {
        /// The frame's index.
        index: u64,
        /// The next index the file expects.
        next: u64,
    },
}

/// What a [`RecordingWriter`] wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WrittenCounts {
    /// Radar frames written with their data.
    pub frames: u64,
    /// Zero-filled frames written in place of frames that never arrived.
    pub filler_frames: u64,
    /// IMU samples written.
    pub imu_samples: u64,
    /// Event lines written.
    pub event_lines: u64,
}

/// A recording directory being written (see the module documentation).
#[derive(Debug)]
pub struct RecordingWriter {
    dir: PathBuf,
    adc: AdcFileWriter<File>,
    imu: File,
    events: File,
    line: Vec<u8>,
    filler: RawCube,
    first_frame_index: Option<u64>,
    counts: WrittenCounts,
}

fn create_file(path: &Path) -> Result<File, RecordingError> {
    File::create(path).map_err(RecordingError::io(path))
}

impl RecordingWriter {
    /// Creates `dir` (and its parents) and the recording's files:
    /// `radar.cfg` (`radar_cfg_text`), `meta.toml` (`meta`), an empty
    /// `adc_data.bin` for frames of `layout`, `imu.csv` with its header and
    /// an empty `events.jsonl`. Existing files are replaced.
    pub fn create(
        dir: &Path,
        radar_cfg_text: &str,
        meta: &RecordingMeta,
        layout: RawFrameLayout,
    ) -> Result<Self, RecordWriteError> {
        std::fs::create_dir_all(dir).map_err(RecordingError::io(dir))?;
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(RecordingError::io(&path))
        };
        write(RADAR_CFG_FILE, radar_cfg_text)?;
        write(META_FILE, &meta.to_toml())?;
        let adc = create_file(&dir.join(ADC_DATA_FILE))?;
        let imu_path = dir.join(IMU_CSV_FILE);
        let mut imu = create_file(&imu_path)?;
        write_imu_csv_header(&mut imu).map_err(RecordingError::io(&imu_path))?;
        let events = create_file(&dir.join(EVENTS_FILE))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            adc: AdcFileWriter::new(adc, layout),
            imu,
            events,
            line: Vec::with_capacity(256),
            filler: RawCube::new(layout),
            first_frame_index: None,
            counts: WrittenCounts::default(),
        })
    }

    /// The index of the first frame written (the recording's t = 0), once
    /// one was.
    pub fn first_frame_index(&self) -> Option<u64> {
        self.first_frame_index
    }

    /// The recording directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Makes `index` the recording's frame 0 before any frame is written,
    /// so that a frame 0 that never arrives is written zero-filled.
    pub fn start_at(&mut self, index: u64) {
        self.first_frame_index.get_or_insert(index);
    }

    /// Appends the radar frame `index` (the reader's frame index). Frames
    /// between the last one written and `index` are written zero-filled
    /// first (counted in [`WrittenCounts::filler_frames`]), so that every
    /// frame stays at its time.
    pub fn write_frame(&mut self, index: u64, cube: &RawCube) -> Result<(), RecordWriteError> {
        let first = *self.first_frame_index.get_or_insert(index);
        let next = first + self.counts.frames + self.counts.filler_frames;
        if index < next {
            return Err(RecordWriteError::OutOfOrder { index, next });
        }
        let path = || self.dir.join(ADC_DATA_FILE);
        for _ in next..index {
            self.adc
                .write_frame(&self.filler)
                .map_err(|source| RecordWriteError::Adc {
                    path: path(),
                    source,
                })?;
            self.counts.filler_frames += 1;
        }
        self.adc
            .write_frame(cube)
            .map_err(|source| RecordWriteError::Adc {
                path: path(),
                source,
            })?;
        self.counts.frames += 1;
        Ok(())
    }

    /// Appends one IMU sample (its `t_s` on the radar frames' clock) as
    /// one line.
    pub fn write_imu(&mut self, sample: &ImuSample) -> Result<(), RecordWriteError> {
        self.line.clear();
        write_imu_csv_sample(&mut self.line, sample).expect("writing to a Vec cannot fail");
        let path = self.dir.join(IMU_CSV_FILE);
        self.imu
            .write_all(&self.line)
            .map_err(RecordingError::io(&path))?;
        self.counts.imu_samples += 1;
        Ok(())
    }

    /// Appends one line (without its newline) to `events.jsonl`.
    pub fn write_event_line(&mut self, line: &str) -> Result<(), RecordWriteError> {
        self.line.clear();
        self.line.extend_from_slice(line.as_bytes());
        self.line.push(b'\n');
        let path = self.dir.join(EVENTS_FILE);
        self.events
            .write_all(&self.line)
            .map_err(RecordingError::io(&path))?;
        self.counts.event_lines += 1;
        Ok(())
    }

    /// What was written so far.
    pub fn counts(&self) -> WrittenCounts {
        self.counts
    }

    /// Flushes every file to the disk (`fsync`) and closes them.
    pub fn finish(self) -> Result<WrittenCounts, RecordWriteError> {
        let adc_path = self.dir.join(ADC_DATA_FILE);
        let adc = self.adc.into_inner();
        for (file, path) in [
            (&adc, adc_path),
            (&self.imu, self.dir.join(IMU_CSV_FILE)),
            (&self.events, self.dir.join(EVENTS_FILE)),
        ] {
            file.sync_all().map_err(RecordingError::io(&path))?;
        }
        Ok(self.counts)
    }
}

/// Sets (or replaces) the `[truth]` of the recording in `dir`, keeping the
/// rest of its `meta.toml`; the file is replaced atomically (written next
/// to it, then renamed).
pub fn label_recording(
    dir: &Path,
    truth: TruthDimensions,
) -> Result<RecordingMeta, RecordingError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(RecordingError::io(&path))?;
    let mut meta = RecordingMeta::parse(&text, &path.display().to_string())?;
    meta.truth = Some(truth);
    // Checks the truth with the same rules as a file read from disk.
    let meta = RecordingMeta::parse(&meta.to_toml(), &path.display().to_string())?;
    let temporary = dir.join(format!("{META_FILE}.new"));
    std::fs::write(&temporary, meta.to_toml()).map_err(RecordingError::io(&temporary))?;
    std::fs::rename(&temporary, &path).map_err(RecordingError::io(&path))?;
    Ok(meta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu_csv::read_imu_csv;
    use crate::Recording;
    use dimrad_core::dca1000::AdcFileReader;
    use num_complex::Complex;

    fn layout() -> RawFrameLayout {
        RawFrameLayout::new(8, 4, 2, 3).expect("layout")
    }

    fn meta() -> RecordingMeta {
        RecordingMeta {
            mount_height_cm: 45.0,
            mount_tilt_deg: -20.0,
            truth: None,
        }
    }

    #[test]
    fn frames_keep_their_times_across_gaps_and_the_recording_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer =
            RecordingWriter::create(dir.path(), "sensorStop\n", &meta(), layout()).unwrap();
        let mut cube = RawCube::new(layout());
        for (index, value) in [(5u64, 1i16), (6, 2), (9, 3)] {
            cube.as_mut_slice().fill(Complex::new(value, -value));
            writer.write_frame(index, &cube).unwrap();
        }
        assert!(matches!(
            writer.write_frame(8, &cube),
            Err(RecordWriteError::OutOfOrder { index: 8, next: 10 })
        ));
        let sample = ImuSample {
            t_s: 0.005,
            accel_mps2: [0.5, 0.25, 9.75],
            gyro_radps: [0.0, -0.125, 0.0],
        };
        writer.write_imu(&sample).unwrap();
        writer.write_event_line("{\"frame\":5}").unwrap();
        let counts = writer.finish().unwrap();
        assert_eq!(
            counts,
            WrittenCounts {
                frames: 3,
                filler_frames: 2,
                imu_samples: 1,
                event_lines: 1
            }
        );
        let recording = Recording::open(dir.path()).unwrap();
        let file = File::open(recording.adc_data.unwrap()).unwrap();
        let mut reader = AdcFileReader::new(file, layout(), 0.1);
        let mut firsts = Vec::new();
        while reader.next_frame(&mut cube).unwrap().is_some() {
            firsts.push(cube.as_slice()[0].re);
        }
        assert_eq!(firsts, [1, 2, 0, 0, 3]);
        let imu = File::open(recording.imu_csv.unwrap()).unwrap();
        let samples: Vec<_> = read_imu_csv(std::io::BufReader::new(imu), "imu.csv")
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(samples, [sample]);
    }

    #[test]
    fn labelling_sets_and_replaces_the_truth() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(META_FILE), meta().to_toml()).unwrap();
        let truth = |depth_cm, height_cm| TruthDimensions {
            depth_cm,
            height_cm,
        };
        label_recording(dir.path(), truth(30.0, 16.0)).unwrap();
        let meta = label_recording(dir.path(), truth(28.5, 17.0)).unwrap();
        assert_eq!(meta.truth, Some(truth(28.5, 17.0)));
        let text = std::fs::read_to_string(dir.path().join(META_FILE)).unwrap();
        assert_eq!(RecordingMeta::parse(&text, "m").unwrap(), meta);
        let error = label_recording(dir.path(), truth(-1.0, 17.0)).unwrap_err();
        assert!(error.to_string().contains("positive dimensions"), "{error}");
    }
}
