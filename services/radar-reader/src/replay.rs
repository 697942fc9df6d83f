//! The `replay` source: a recording's `adc_data.bin` (raw cubes) or
//! `uart.dat` (point clouds), paced at the frame period or as fast as
//! possible without ever running ahead of the DSP worker (backpressure,
//! [`dimrad_ipc::flow`]: an unpaced replay drops no frame). The same payload writers as the live sources fill the frames.
//!
//! A recording with a worker state (`worker_state.bin`, begun in the middle
//! of a run) is numbered from the live index of its first frame, as
//! `dimrad replay` numbers it; the supervisor moves the clock origin to
//! that frame's live time.

use std::cell::RefCell;
use std::fs::File;
use std::io::{ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::time::Duration;

use dimrad_core::clock::to_ns;
use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::{recording_max_jump, DecoderLimits, FrameNumbering, TlvStreamDecoder};
use dimrad_ipc::flow::WorkerProgress;
use dimrad_ipc::payload::{
    check_cube_capacity, check_point_capacity, CubeStreamStats, PointCloudFrame, RadarCubeFrame,
    SourceKind,
};
use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns, Stage};
use dimrad_ipc::Ipc;
use dimrad_recording::worker_state::{WorkerStateFile, WORKER_STATE_FILE};
use dimrad_recording::{ADC_DATA_FILE, RADAR_CFG_FILE, UART_DATA_FILE};
use dimrad_runtime::runtime::{Pacer, Shutdown};
use dimrad_settings::radar_cfg::read_radar_cfg;

use crate::common::{
    count_publish, should_stop, AllocationMeter, ReaderError, RunOptions, RunSummary,
};
use crate::frames::{fill_cube, fill_points, FrameMeta};
use crate::settings::{RadarReaderSettings, ReplayFile};
use crate::uart::{count_numbering, uart_stream_stats};

/// When a replay's frames are due, and how long its services outlive the
/// last one.
struct Schedule {
    pacer: Pacer,
    /// Frames of the recording before this one are not published (a
    /// restarted reader continues where the system was).
    first_index: u64,
    /// The published index of the recording's frame 0.
    index_offset: u64,
    linger: Duration,
    /// Unpaced: the DSP worker's progress, which the replay never runs
    /// ahead of by more than [`UNPACED_LEAD_FRAMES`] (its buffer holds 4).
    backpressure: Option<RefCell<WorkerProgress>>,
}

/// How many frame periods an unpaced replay may run ahead of the worker's
/// latest event: frames t ≤ latest + 2 periods are in flight, at most 3,
/// within the worker's subscriber buffer of 4.
const UNPACED_LEAD_FRAMES: u64 = 2;

/// How long an unpaced replay waits for a worker that makes no progress.
const STALL_TIMEOUT: Duration = Duration::from_secs(2);

impl Schedule {
    /// Waits until the frame at `t_s` (sensor time `t_ns`) is due: its time
    /// when paced, else the worker having caught up; false on shutdown.
    fn wait_until(
        &self,
        t_s: f64,
        t_ns: u64,
        period_ns: u64,
        shutdown: &Shutdown,
        summary: &mut RunSummary,
    ) -> Result<bool, ReaderError> {
        let Some(progress) = &self.backpressure else {
            return Ok(self.pacer.wait_until(t_s, shutdown));
        };
        let mut progress = progress.borrow_mut();
        let due = progress.wait_until_due(t_ns, UNPACED_LEAD_FRAMES * period_ns, &|| {
            shutdown.is_requested()
        })?;
        summary.backpressure_stalls = progress.stalls();
        Ok(due)
    }
}

/// The first frame a replay publishes: 0, or for a restarted reader the
/// frame after the system's latest event, and when paced the frame due now.
fn first_index(options: &RunOptions, pace: bool, period_ns: u64) -> u64 {
    match options.resume {
        None => 0,
        Some(resume) if pace => resume.first_index(monotonic_ns(), period_ns),
        Some(resume) => resume.after_frame + 1,
    }
}

fn open(path: &Path) -> Result<File, ReaderError> {
    File::open(path).map_err(|error| ReaderError::Recording {
        path: path.to_owned(),
        source: error,
    })
}

/// Replays the configured recording to its end (or until shutdown).
pub(crate) fn run(
    ipc: &Ipc,
    settings: &RadarReaderSettings,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let recording = &settings.replay.recording;
    if recording.as_os_str().is_empty() {
        return Err(ReaderError::NoRecording);
    }
    let radar = read_radar_cfg(&recording.join(RADAR_CFG_FILE))?;
    let adc = recording.join(ADC_DATA_FILE);
    let uart = recording.join(UART_DATA_FILE);
    let use_adc = match settings.replay.file {
        ReplayFile::Adc => true,
        ReplayFile::Uart => false,
        ReplayFile::Auto => adc.exists(),
    };
    let origin_ns = options.clock_origin_ns.unwrap_or_else(monotonic_ns);
    let period_s = radar.derived().frame_period_s;
    let state_path = recording.join(WORKER_STATE_FILE);
    let index_offset = if state_path.is_file() {
        WorkerStateFile::read(&state_path)?.first_frame_index
    } else {
        0
    };
    let published_first = first_index(options, settings.replay.pace, to_ns(period_s));
    if published_first > 0 {
        tracing::info!("restarted: the replay continues at frame {published_first}");
    }
    let first_index = published_first.saturating_sub(index_offset);
    let backpressure = if settings.replay.pace {
        None
    } else {
        Some(RefCell::new(WorkerProgress::open(
            ipc,
            origin_ns,
            STALL_TIMEOUT,
        )?))
    };
    let schedule = Schedule {
        // A replay is paced from its start, whatever its clock origin; a
        // restarted one so that its first frame is due now.
        pacer: Pacer::new(
            monotonic_ns().saturating_sub(to_ns(first_index as f64 * period_s)),
            settings.replay.pace,
        ),
        first_index,
        index_offset,
        linger: Duration::from_millis(settings.replay.linger_ms),
        backpressure,
    };
    if use_adc {
        replay_adc(
            ipc,
            &radar,
            &recording.join(RADAR_CFG_FILE),
            adc,
            origin_ns,
            &schedule,
            options,
            summary,
        )
    } else {
        replay_uart(ipc, &radar, uart, origin_ns, &schedule, options, summary)
    }
}

#[allow(clippy::too_many_arguments)]
fn replay_adc(
    ipc: &Ipc,
    radar: &RadarConfig,
    cfg_path: &Path,
    path: PathBuf,
    origin_ns: u64,
    schedule: &Schedule,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let layout = radar
        .raw_frame_layout()
        .map_err(|error| ReaderError::RawLayout {
            path: cfg_path.to_owned(),
            source: error,
        })?;
    let capacity = check_cube_capacity(layout)?;
    let period_s = radar.derived().frame_period_s;
    let period_ns = to_ns(period_s);
    let mut file = open(&path)?;
    let mut publisher = ipc.publisher::<RadarCubeFrame>(Stage::ReaderPublish)?;
    let mut bytes = vec![0u8; layout.frame_bytes()].into_boxed_slice();
    let mut meter = AllocationMeter::new(&publisher);
    let mut index = 0u64;
    while !should_stop(options, summary) {
        meter.begin(summary.frames_published);
        let filled = read_full(&mut file, &mut bytes).map_err(|error| ReaderError::Recording {
            path: path.clone(),
            source: error,
        })?;
        if filled < bytes.len() {
            if filled > 0 {
                summary.replay_trailing_bytes = filled as u64;
                tracing::warn!(
                    "{}: the last {filled} bytes are a partial frame and are ignored",
                    path.display()
                );
            }
            break;
        }
        if index < schedule.first_index {
            index += 1;
            meter.end(summary);
            continue;
        }
        let t_s = index as f64 * period_s;
        let t_ns = sensor_time_ns(origin_ns, t_s);
        if !schedule.wait_until(t_s, t_ns, period_ns, &options.shutdown, summary)? {
            break;
        }
        let meta = FrameMeta {
            source: SourceKind::Replay,
            frame_index: schedule.index_offset + index,
            t_ns,
            acquisition_complete_ns: monotonic_ns(),
        };
        let stats = CubeStreamStats {
            frames_complete: index + 1,
            ..CubeStreamStats::default()
        };
        let result = publisher.publish(|out| fill_cube(out, capacity, &bytes, 0, &meta, stats));
        count_publish(summary, result);
        summary.frames_complete += 1;
        index += 1;
        meter.end(summary);
    }
    linger(schedule.linger, options);
    Ok(())
}

/// Reads until `buf` is full or the file ends; returns the bytes read.
fn read_full(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match file.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(error) => return Err(error),
        }
    }
    Ok(filled)
}

fn replay_uart(
    ipc: &Ipc,
    radar: &RadarConfig,
    path: PathBuf,
    origin_ns: u64,
    schedule: &Schedule,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let limits = DecoderLimits::default();
    check_point_capacity(limits.max_points)?;
    let mut decoder = TlvStreamDecoder::new(limits);
    let period_s = radar.derived().frame_period_s;
    let period_ns = to_ns(period_s);
    let mut file = open(&path)?;
    let mut publisher = ipc.publisher::<PointCloudFrame>(Stage::ReaderPublish)?;
    let mut buf = [0u8; 4096];
    let mut numbering = FrameNumbering::starting_at(0);
    let max_jump = recording_max_jump(period_s);
    let mut stopped = false;
    let mut failed = None;
    let mut meter = AllocationMeter::new(&publisher);
    while !stopped && !should_stop(options, summary) {
        meter.begin(summary.frames_published);
        let read = match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(error) if error.kind() == ErrorKind::Interrupted => continue,
            Err(error) => {
                return Err(ReaderError::Recording {
                    path: path.clone(),
                    source: error,
                })
            }
        };
        let before = decoder.stats();
        decoder.push(&buf[..read], |frame| {
            if stopped || should_stop(options, summary) {
                stopped = true;
                return;
            }
            // One numbering for live and recorded UART frames: a plausible
            // jump of the device's number is a gap (conventions §3.3: a
            // frame's time follows its index, so a lost frame leaves a gap
            // instead of shifting the clock), any other is a counted glitch.
            let Some(numbered) = numbering.number(frame.header.frame_number, max_jump) else {
                return;
            };
            if numbered.index < schedule.first_index {
                return;
            }
            let t_s = numbered.index as f64 * period_s;
            let t_ns = sensor_time_ns(origin_ns, t_s);
            match schedule.wait_until(t_s, t_ns, period_ns, &options.shutdown, summary) {
                Ok(true) => {}
                Ok(false) => {
                    stopped = true;
                    return;
                }
                Err(error) => {
                    failed = Some(error);
                    stopped = true;
                    return;
                }
            }
            let meta = FrameMeta {
                source: SourceKind::Replay,
                frame_index: schedule.index_offset + numbered.index,
                t_ns,
                acquisition_complete_ns: monotonic_ns(),
            };
            let stats = uart_stream_stats(before, numbering.stats(), 0);
            let result = publisher.publish(|out| fill_points(out, frame, &meta, stats));
            count_publish(summary, result);
        });
        let after = decoder.stats();
        summary.uart_bytes_in = after.bytes_in;
        summary.uart_skipped_bytes = after.skipped_bytes;
        summary.uart_malformed_frames = after.malformed_frames;
        count_numbering(summary, numbering.stats());
        meter.end(summary);
        if let Some(error) = failed.take() {
            return Err(error);
        }
    }
    let end = decoder.finish();
    summary.uart_skipped_bytes = end.skipped_bytes;
    linger(schedule.linger, options);
    Ok(())
}

/// Called with the publisher still alive: keeps it (and so the frames still
/// queued for subscribers) for `linger` after the last frame, since
/// iceoryx2 drops a departed publisher's unread samples, which an unpaced
/// replay (or simulation) would otherwise lose.
pub(crate) fn linger(linger: Duration, options: &RunOptions) {
    let _ = options.shutdown.sleep(linger);
}
