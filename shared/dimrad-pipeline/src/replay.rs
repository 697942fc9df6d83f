//! A recording replayed through the per-frame chain, frame by frame, with
//! the live system's rule for the IMU: a frame acquired at t sees exactly
//! the IMU samples with t_s ≤ t. Times go through [`dimrad_core::clock`], as
//! they do in the running system.
//!
//! Raw ADC (`adc_data.bin`) goes through the DSP chain; a UART capture
//! (`uart.dat`) brings the chip's own point cloud. Frame times follow
//! conventions §3.2 and §3.3. A missing, malformed or truncated `imu.csv`
//! never yields numbers: the frames it cannot serve carry the lookup error
//! and no estimate, and the summary says why.
//!
//! A recording of the running system begun in the middle of a run holds
//! `worker_state.bin`: the replay then starts from the live chain's state,
//! numbers and times the frames as the live system did, and so gives the
//! live events (docs/recording.md).

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use dimrad_core::clock::{seconds, to_ns};
use dimrad_core::dca1000::{AdcFileReader, AdcReadError, RawCube};
use dimrad_core::imu::ImuSample;
use dimrad_core::radar_config::{CfgError, RadarConfig, RawLayoutError};
use dimrad_core::tlv::{recording_max_jump, DecoderLimits, FrameNumbering, TlvStreamDecoder};
use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_dimensioning::pipeline::Mount;
use dimrad_recording::imu_csv::{read_imu_csv, ImuCsvReader};
use dimrad_recording::worker_state::WorkerStateFile;
use dimrad_recording::{Recording, RecordingError};

use crate::config::PipelineConfig;
use crate::frame::{FramePipeline, FrameResult, PipelineBuildError};

/// Which capture of a recording to replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RadarCapture {
    /// `adc_data.bin` through the host DSP chain.
    RawAdc,
    /// `uart.dat`: the chip's point clouds.
    Uart,
}

/// One replayed frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayFrame<'a> {
    /// Frame index from the start of the recording (UART: frameNumber minus
    /// the first frame's), plus the live index of its first frame for a
    /// recording with a worker state.
    pub frame: u64,
    /// What the chain made of it.
    pub result: FrameResult<'a>,
}

/// What a replay went through.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplaySummary {
    /// Frames replayed.
    pub frames: u64,
    /// Frames with an initial estimate.
    pub frames_with_estimate: u64,
    /// Frames that had no valid γ (IMU missing, stale or not yet started).
    pub frames_without_imu: u64,
    /// IMU samples fed to the chain.
    pub imu_samples: u64,
    /// Why the IMU stopped before the radar did, if it did: missing file,
    /// malformed line (file:line: what).
    pub imu_problem: Option<String>,
    /// Bytes of a trailing partial raw frame, ignored.
    pub trailing_partial_bytes: usize,
    /// UART bytes that belonged to no frame.
    pub uart_skipped_bytes: u64,
    /// The chain started from the recording's `worker_state.bin`.
    pub worker_state_restored: bool,
    /// Why the recording's worker state could not be used (the chain then
    /// started afresh, and its first frames may differ from the live ones).
    pub worker_state_problem: Option<String>,
}

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording directory is incomplete or malformed.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// Its `radar.cfg` does not parse.
    #[error(transparent)]
    RadarConfig(#[from] CfgError),
    /// Its radar configuration allows no raw capture.
    #[error("{file}: {source}")]
    RawLayout {
        /// The configuration file.
        file: PathBuf,
        /// Why.
        source: RawLayoutError,
    },
    /// The chain rejected the configuration.
    #[error(transparent)]
    Build(#[from] PipelineBuildError),
    /// The requested capture is not in the recording.
    #[error("{}: no {what} in this recording", dir.display())]
    NoSuchCapture {
        /// The recording.
        dir: PathBuf,
        /// The missing file.
        what: &'static str,
    },
    /// A capture could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The raw capture could not be read.
    #[error("{}: {source}", path.display())]
    Adc {
        /// The file.
        path: PathBuf,
        /// Why.
        source: AdcReadError,
    },
}

/// The mount of a recording's `meta.toml`.
pub fn recording_mount(recording: &Recording) -> Mount {
    Mount {
        height_cm: recording.meta.mount_height_cm as f32,
        tilt_rad: (recording.meta.mount_tilt_deg as f32).to_radians(),
    }
}

/// Parses a recording's `radar.cfg`.
pub fn recording_radar_config(recording: &Recording) -> Result<RadarConfig, ReplayError> {
    Ok(RadarConfig::parse(
        &recording.radar_cfg_text,
        &recording.radar_cfg_path().display().to_string(),
    )?)
}

/// The chain for a recording: its radar configuration and mount.
pub fn pipeline_for(
    recording: &Recording,
    config: &PipelineConfig,
    network: Option<EnhancementNetwork>,
) -> Result<FramePipeline, ReplayError> {
    let radar = recording_radar_config(recording)?;
    Ok(FramePipeline::new(
        &radar,
        config,
        recording_mount(recording),
        network,
    )?)
}

/// The capture replayed when none is asked for: raw ADC if present, else UART.
pub fn default_capture(recording: &Recording) -> RadarCapture {
    if recording.adc_data.is_some() {
        RadarCapture::RawAdc
    } else {
        RadarCapture::Uart
    }
}

/// Replays `capture` of `recording` through `pipeline` (built for it, see
/// [`pipeline_for`]), calling `on_frame` for every frame in order.
pub fn replay(
    recording: &Recording,
    capture: RadarCapture,
    pipeline: &mut FramePipeline,
    mut on_frame: impl FnMut(&ReplayFrame<'_>),
) -> Result<ReplaySummary, ReplayError> {
    let radar = recording_radar_config(recording)?;
    let frame_period_s = radar.derived().frame_period_s;
    let mut summary = ReplaySummary::default();
    let saved = recording.read_worker_state()?;
    let clock = ReplayClock::of(saved.as_ref());
    if let Some(saved) = &saved {
        match pipeline.restore_state(&saved.chain_state) {
            Ok(()) => summary.worker_state_restored = true,
            Err(error) => {
                summary.worker_state_problem = Some(format!(
                    "{}: {error}; replayed from a fresh state",
                    recording
                        .dir
                        .join(dimrad_recording::worker_state::WORKER_STATE_FILE)
                        .display()
                ))
            }
        }
    }
    let mut imu = ImuFeed::open(recording, clock)?;
    let mut account = |summary: &mut ReplaySummary, frame: &ReplayFrame<'_>| {
        summary.frames += 1;
        if frame.result.inclination.is_err() {
            summary.frames_without_imu += 1;
        }
        if frame.result.estimate.is_some_and(|e| e.initial.is_some()) {
            summary.frames_with_estimate += 1;
        }
        on_frame(frame);
    };
    match capture {
        RadarCapture::RawAdc => {
            let path = recording
                .adc_data
                .clone()
                .ok_or(ReplayError::NoSuchCapture {
                    dir: recording.dir.clone(),
                    what: dimrad_recording::ADC_DATA_FILE,
                })?;
            let layout = radar
                .raw_frame_layout()
                .map_err(|source| ReplayError::RawLayout {
                    file: recording.radar_cfg_path(),
                    source,
                })?;
            let file = open(&path)?;
            let mut reader = AdcFileReader::new(BufReader::new(file), layout, frame_period_s);
            let mut cube = RawCube::new(layout);
            while let Some(info) =
                reader
                    .next_frame(&mut cube)
                    .map_err(|source| ReplayError::Adc {
                        path: path.clone(),
                        source,
                    })?
            {
                let t_s = clock.t_s(info.t_s);
                imu.feed_until(t_s, pipeline, &mut summary);
                let result = pipeline.process_cube(cube.view(), t_s);
                account(
                    &mut summary,
                    &ReplayFrame {
                        frame: clock.frame(info.index),
                        result,
                    },
                );
            }
            summary.trailing_partial_bytes = reader.trailing_partial_bytes();
        }
        RadarCapture::Uart => {
            let path = recording
                .uart_data
                .clone()
                .ok_or(ReplayError::NoSuchCapture {
                    dir: recording.dir.clone(),
                    what: dimrad_recording::UART_DATA_FILE,
                })?;
            let mut file = open(&path)?;
            let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
            let mut numbering = FrameNumbering::starting_at(0);
            let max_jump = recording_max_jump(frame_period_s);
            let mut chunk = vec![0u8; 64 * 1024];
            loop {
                let read = match file.read(&mut chunk) {
                    Ok(0) => break,
                    Ok(read) => read,
                    Err(error) if error.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(source) => return Err(ReplayError::Io { path, source }),
                };
                decoder.push(&chunk[..read], |frame| {
                    // The radar reader's numbering of a UART stream: a
                    // glitched number never moves the index, a repeat is
                    // dropped.
                    let Some(numbered) = numbering.number(frame.header.frame_number, max_jump)
                    else {
                        return;
                    };
                    let index = numbered.index;
                    let t_s = clock.t_s(index as f64 * frame_period_s);
                    imu.feed_until(t_s, pipeline, &mut summary);
                    let result = pipeline.process_points(frame, t_s);
                    account(
                        &mut summary,
                        &ReplayFrame {
                            frame: clock.frame(index),
                            result,
                        },
                    );
                });
            }
            summary.uart_skipped_bytes = decoder.finish().skipped_bytes;
        }
    }
    if let Some(problem) = imu.problem {
        summary.imu_problem = Some(problem);
    }
    Ok(summary)
}

fn open(path: &Path) -> Result<File, ReplayError> {
    File::open(path).map_err(|source| ReplayError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// How a replay numbers and times its frames: from 0 on the recording's
/// own clock, or, for a recording with a worker state, as the live system
/// did. Times go through nanoseconds, as they do in the running system.
#[derive(Debug, Clone, Copy, Default)]
struct ReplayClock {
    first_frame_index: u64,
    first_frame_offset_ns: u64,
}

impl ReplayClock {
    fn of(saved: Option<&WorkerStateFile>) -> Self {
        saved.map_or_else(Self::default, |saved| Self {
            first_frame_index: saved.first_frame_index,
            first_frame_offset_ns: saved.first_frame_offset_ns,
        })
    }

    /// The chain's time of a moment `t_s` after the recording's frame 0.
    fn t_s(self, t_s: f64) -> f64 {
        seconds(to_ns(t_s) + self.first_frame_offset_ns)
    }

    /// The index of the recording's frame `index`.
    fn frame(self, index: u64) -> u64 {
        self.first_frame_index + index
    }
}

/// The recording's IMU samples, handed to the chain up to each frame's time.
struct ImuFeed {
    clock: ReplayClock,
    reader: Option<ImuCsvReader<BufReader<File>>>,
    /// The first sample not yet handed out (later than the last frame time).
    pending: Option<ImuSample>,
    problem: Option<String>,
}

impl ImuFeed {
    fn open(recording: &Recording, clock: ReplayClock) -> Result<Self, ReplayError> {
        let Some(path) = &recording.imu_csv else {
            return Ok(Self {
                clock,
                reader: None,
                pending: None,
                problem: Some(format!(
                    "{}: no {}: frames have no inclination and no estimate",
                    recording.dir.display(),
                    dimrad_recording::IMU_CSV_FILE
                )),
            });
        };
        let file = open(path)?;
        Ok(Self {
            clock,
            reader: Some(read_imu_csv(
                BufReader::new(file),
                &path.display().to_string(),
            )),
            pending: None,
            problem: None,
        })
    }

    fn feed_until(&mut self, t_s: f64, pipeline: &mut FramePipeline, summary: &mut ReplaySummary) {
        loop {
            let next = match self.pending.take() {
                Some(sample) => sample,
                None => match self.reader.as_mut().and_then(Iterator::next) {
                    Some(Ok(sample)) => ImuSample {
                        t_s: self.clock.t_s(sample.t_s),
                        ..sample
                    },
                    Some(Err(error)) => {
                        self.problem = Some(error.to_string());
                        self.reader = None;
                        return;
                    }
                    None => return,
                },
            };
            if next.t_s > t_s {
                self.pending = Some(next);
                return;
            }
            pipeline.push_imu(&next);
            summary.imu_samples += 1;
        }
    }
}
