//! The `replay` source: a recording's `adc_data.bin` (raw cubes) or
//! `uart.dat` (point clouds), paced at the frame period or as fast as
//! possible. The same payload writers as the live sources fill the frames.

use std::fs::File;
use std::io::{ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::time::Duration;

use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::{DecoderLimits, TlvStreamDecoder};
use dimrad_ipc::payload::{
    check_cube_capacity, check_point_capacity, CubeStreamStats, PointCloudFrame, RadarCubeFrame,
    SourceKind, UartStreamStats,
};
use dimrad_ipc::runtime::Pacer;
use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns, Stage};
use dimrad_ipc::Ipc;
use dimrad_recording::{ADC_DATA_FILE, RADAR_CFG_FILE, UART_DATA_FILE};

use crate::frames::{fill_cube, fill_points, FrameMeta};
use crate::settings::{RadarReaderSettings, ReplayFile};
use crate::{
    count_publish, read_cfg, should_stop, AllocationMeter, ReaderError, RunOptions, RunSummary,
};

/// When a replay's frames are due, and how long its services outlive the
/// last one.
struct Schedule {
    pacer: Pacer,
    linger: Duration,
}

fn open(path: &Path) -> Result<File, ReaderError> {
    File::open(path).map_err(|error| ReaderError::Recording {
        path: path.to_owned(),
        error,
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
    let radar = read_cfg(&recording.join(RADAR_CFG_FILE))?;
    let adc = recording.join(ADC_DATA_FILE);
    let uart = recording.join(UART_DATA_FILE);
    let use_adc = match settings.replay.file {
        ReplayFile::Adc => true,
        ReplayFile::Uart => false,
        ReplayFile::Auto => adc.exists(),
    };
    let origin_ns = options.clock_origin_ns.unwrap_or_else(monotonic_ns);
    let schedule = Schedule {
        // A replay is paced from its start, whatever its clock origin.
        pacer: Pacer::new(monotonic_ns(), settings.replay.pace),
        linger: Duration::from_millis(settings.replay.linger_ms),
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
            error,
        })?;
    let capacity = check_cube_capacity(layout)?;
    let period_s = radar.derived().frame_period_s;
    let mut file = open(&path)?;
    let mut publisher = ipc.publisher::<RadarCubeFrame>(Stage::ReaderPublish)?;
    let mut bytes = vec![0u8; layout.frame_bytes()].into_boxed_slice();
    let mut meter = AllocationMeter::default();
    let mut index = 0u64;
    while !should_stop(options, summary) {
        meter.begin(summary.frames_published);
        let filled = read_full(&mut file, &mut bytes).map_err(|error| ReaderError::Recording {
            path: path.clone(),
            error,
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
        let t_s = index as f64 * period_s;
        if !schedule.pacer.wait_until(t_s, &options.shutdown) {
            break;
        }
        let meta = FrameMeta {
            source: SourceKind::Replay,
            frame_index: index,
            t_ns: sensor_time_ns(origin_ns, t_s),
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
    let mut file = open(&path)?;
    let mut publisher = ipc.publisher::<PointCloudFrame>(Stage::ReaderPublish)?;
    let mut buf = [0u8; 4096];
    let mut first_frame_number: Option<u32> = None;
    let mut stopped = false;
    let mut meter = AllocationMeter::default();
    while !stopped && !should_stop(options, summary) {
        meter.begin(summary.frames_published);
        let read = match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(error) if error.kind() == ErrorKind::Interrupted => continue,
            Err(error) => {
                return Err(ReaderError::Recording {
                    path: path.clone(),
                    error,
                })
            }
        };
        let before = decoder.stats();
        decoder.push(&buf[..read], |frame| {
            if stopped || should_stop(options, summary) {
                stopped = true;
                return;
            }
            let number = frame.header.frame_number;
            let first = *first_frame_number.get_or_insert(number);
            // Conventions §3.3: a frame's time follows its frame number, so
            // a lost frame leaves a gap instead of shifting the clock.
            let t_s = f64::from(number.wrapping_sub(first)) * period_s;
            if !schedule.pacer.wait_until(t_s, &options.shutdown) {
                stopped = true;
                return;
            }
            let meta = FrameMeta {
                source: SourceKind::Replay,
                frame_index: u64::from(number),
                t_ns: sensor_time_ns(origin_ns, t_s),
                acquisition_complete_ns: monotonic_ns(),
            };
            let stats = UartStreamStats {
                bytes_in: before.bytes_in,
                skipped_bytes: before.skipped_bytes,
                malformed_frames: before.malformed_frames,
                ..UartStreamStats::default()
            };
            let result = publisher.publish(|out| fill_points(out, frame, &meta, stats));
            count_publish(summary, result);
        });
        let after = decoder.stats();
        summary.uart_bytes_in = after.bytes_in;
        summary.uart_skipped_bytes = after.skipped_bytes;
        summary.uart_malformed_frames = after.malformed_frames;
        meter.end(summary);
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
