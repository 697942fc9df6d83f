//! The `uart` source: the IWR1642 demo's CLI handshake, then its TLV
//! point-cloud frames from the data port.

use std::io::{ErrorKind, Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::{DecoderLimits, TlvStreamDecoder};
use dimrad_ipc::payload::{check_point_capacity, PointCloudFrame, SourceKind, UartStreamStats};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::Ipc;
use serialport::{SerialPort, TTYPort};
use thiserror::Error;

use crate::frames::{fill_points, FrameMeta};
use crate::settings::{RadarReaderSettings, UartSettings};
use crate::{count_publish, should_stop, AllocationMeter, ReaderError, RunOptions, RunSummary};

/// The demo's prompt, which precedes the echo of each line.
const PROMPT: &str = "mmwDemo:/>";
/// How long one read of a port may block (bounds the shutdown latency).
const POLL_INTERVAL: Duration = Duration::from_millis(20);

/// Why the configuration handshake failed.
#[derive(Debug, Error)]
pub enum HandshakeError {
    /// The device answered a line with an error.
    #[error("{file}:{line}: the device rejected `{command}`: {reply:?}")]
    Rejected {
        /// The configuration file.
        file: String,
        /// Its line number.
        line: usize,
        /// The line sent.
        command: String,
        /// The device's answer.
        reply: String,
    },
    /// The device did not answer a line in time.
    #[error("{file}:{line}: no answer to `{command}` within {timeout_ms} ms (is the demo firmware running on {port}?)")]
    Silent {
        /// The configuration file.
        file: String,
        /// Its line number.
        line: usize,
        /// The line sent.
        command: String,
        /// The timeout.
        timeout_ms: u64,
        /// The CLI port.
        port: String,
    },
}

/// A connection failure that a reconnect may cure.
#[derive(Debug, Error)]
enum DeviceLost {
    #[error("cannot open {port}: {error}")]
    Open {
        port: String,
        error: serialport::Error,
    },
    #[error("{port}: {error}")]
    Io { port: String, error: std::io::Error },
    #[error("{port}: the device closed the port")]
    Eof { port: String },
    #[error("{port}: no data for {silent_ms} ms")]
    Silent { port: String, silent_ms: u64 },
}

enum Failure {
    Lost(DeviceLost),
    Fatal(HandshakeError),
}

fn open(path: &Path, baud: u32) -> Result<TTYPort, DeviceLost> {
    serialport::new(path.to_string_lossy(), baud)
        .timeout(POLL_INTERVAL)
        .open_native()
        .map_err(|error| DeviceLost::Open {
            port: path.display().to_string(),
            error,
        })
}

fn io_lost(path: &Path, error: std::io::Error) -> DeviceLost {
    DeviceLost::Io {
        port: path.display().to_string(),
        error,
    }
}

/// Sends every command line of the configuration, one at a time, waiting
/// for the device's `Done`.
fn configure(
    cli: &mut TTYPort,
    settings: &UartSettings,
    radar: &RadarConfig,
    cfg_file: &str,
) -> Result<(), Failure> {
    let port = &settings.cli_port;
    // Whatever the device printed before (banner, prompt) is not an answer.
    let _ = cli.clear(serialport::ClearBuffer::Input);
    let mut pending = String::new();
    for line in radar.commands() {
        let command = line.text.as_str();
        if command.is_empty() || command.starts_with('%') {
            continue;
        }
        cli.write_all(command.as_bytes())
            .and_then(|()| cli.write_all(b"\n"))
            .map_err(|error| Failure::Lost(io_lost(port, error)))?;
        match wait_reply(cli, &mut pending, settings.reply_timeout())
            .map_err(|error| Failure::Lost(io_lost(port, error)))?
        {
            Reply::Done => {}
            Reply::Error(reply) => {
                return Err(Failure::Fatal(HandshakeError::Rejected {
                    file: cfg_file.to_owned(),
                    line: line.line,
                    command: command.to_owned(),
                    reply,
                }))
            }
            Reply::Timeout => {
                return Err(Failure::Fatal(HandshakeError::Silent {
                    file: cfg_file.to_owned(),
                    line: line.line,
                    command: command.to_owned(),
                    timeout_ms: settings.reply_timeout_ms,
                    port: port.display().to_string(),
                }))
            }
        }
    }
    Ok(())
}

enum Reply {
    Done,
    Error(String),
    Timeout,
}

/// Reads CLI lines until `Done`, an error line, or the timeout; echoes,
/// prompts and banners are skipped.
fn wait_reply(
    cli: &mut TTYPort,
    pending: &mut String,
    timeout: Duration,
) -> std::io::Result<Reply> {
    let deadline = Instant::now() + timeout;
    let mut buf = [0u8; 256];
    loop {
        while let Some(end) = pending.find('\n') {
            let line: String = pending.drain(..=end).collect();
            let mut text = line.trim();
            while let Some(rest) = text.strip_prefix(PROMPT) {
                text = rest.trim();
            }
            if text == "Done" {
                return Ok(Reply::Done);
            }
            if text.starts_with("Error") || text.contains("is not recognized as a CLI command") {
                return Ok(Reply::Error(text.to_owned()));
            }
        }
        if Instant::now() >= deadline {
            return Ok(Reply::Timeout);
        }
        match cli.read(&mut buf) {
            Ok(0) => return Err(ErrorKind::UnexpectedEof.into()),
            Ok(n) => pending.push_str(&String::from_utf8_lossy(&buf[..n])),
            Err(error) if error.kind() == ErrorKind::TimedOut => {}
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(error) => return Err(error),
        }
    }
}

/// Runs the UART source until shutdown; reconnects on device loss.
pub(crate) fn run(
    ipc: &Ipc,
    radar: &RadarConfig,
    settings: &RadarReaderSettings,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let uart = &settings.uart;
    let limits = DecoderLimits::default();
    check_point_capacity(limits.max_points)?;
    let mut decoder = TlvStreamDecoder::new(limits);
    let mut publisher = ipc.publisher::<PointCloudFrame>(Stage::ReaderPublish)?;
    let cfg_file = settings.radar_cfg.display().to_string();
    let mut backoff = settings.reconnect.backoff();
    let mut state = StreamState {
        frame_period_ns: dimrad_core::clock::to_ns(radar.derived().frame_period_s),
        ..StreamState::default()
    };
    let mut connected_before = false;
    while !should_stop(options, summary) {
        let result = open(&uart.cli_port, uart.cli_baud)
            .and_then(|cli| open(&uart.data_port, uart.data_baud).map(|data| (cli, data)));
        let (mut cli, mut data) = match result {
            Ok(ports) => ports,
            Err(lost) => {
                let delay = backoff.next_delay();
                tracing::warn!("radar not reachable ({lost}); retrying in {delay:?}");
                if !options.shutdown.sleep(delay) {
                    break;
                }
                continue;
            }
        };
        match configure(&mut cli, uart, radar, &cfg_file) {
            Ok(()) => {}
            Err(Failure::Fatal(error)) => return Err(error.into()),
            Err(Failure::Lost(lost)) => {
                tracing::error!("radar lost while configuring: {lost}");
                let _ = options.shutdown.sleep(backoff.next_delay());
                continue;
            }
        }
        summary.configurations += 1;
        if connected_before {
            summary.reconnects += 1;
        }
        connected_before = true;
        backoff.reset();
        tracing::info!(
            "radar configured ({} lines of {cfg_file}); streaming from {}",
            radar.commands().len(),
            uart.data_port.display()
        );
        // The device numbers its frames from 1 again after sensorStart.
        state.new_configuration();
        let lost = stream(
            &mut data,
            uart,
            &mut decoder,
            &mut publisher,
            &mut state,
            options,
            summary,
        );
        decoder.finish();
        match lost {
            None => {
                // Shutdown or frame limit: stop the sensor, best effort.
                let _ = cli.write_all(b"sensorStop\n");
                let mut pending = String::new();
                let _ = wait_reply(&mut cli, &mut pending, uart.reply_timeout());
                break;
            }
            Some(lost) => {
                let delay = backoff.next_delay();
                tracing::error!("radar lost: {lost}; reconnecting in {delay:?}");
                drop((cli, data));
                if !options.shutdown.sleep(delay) {
                    break;
                }
            }
        }
    }
    Ok(())
}

#[derive(Debug, Default)]
struct StreamState {
    last_frame_number: Option<u32>,
    frames_lost: u64,
    /// The index the next frame gets if it follows the last one.
    next_index: u64,
    /// The first frame of the current configuration: its index and its
    /// device frame number.
    first_of_configuration: Option<(u64, u32)>,
    /// When the last frame was published (CLOCK_MONOTONIC ns).
    last_frame_ns: Option<u64>,
    /// The configured frame period.
    frame_period_ns: u64,
}

impl StreamState {
    /// A new configuration (after a reconnect) numbers its frames from 1
    /// again: frames are no longer counted against the old numbers.
    fn new_configuration(&mut self) {
        self.last_frame_number = None;
        self.first_of_configuration = None;
    }

    /// The frame index of device frame `number`, published at `now_ns`:
    /// the device's number in the first configuration; after a reconnect
    /// the indices continue after the last frame, skipping the frame
    /// periods the outage took, so they never go back and the deadline
    /// monitor sees the gap.
    fn index_of(&mut self, number: u32, now_ns: u64) -> u64 {
        let (next_index, last_frame_ns, period_ns) =
            (self.next_index, self.last_frame_ns, self.frame_period_ns);
        let (first_index, first_number) = *self.first_of_configuration.get_or_insert_with(|| {
            let first_index = match last_frame_ns {
                None => u64::from(number),
                Some(last_ns) if period_ns > 0 => {
                    let periods =
                        (now_ns.saturating_sub(last_ns) as f64 / period_ns as f64).round();
                    next_index + (periods as u64).saturating_sub(1)
                }
                Some(_) => next_index,
            };
            (first_index, number)
        });
        let index = first_index + u64::from(number.wrapping_sub(first_number));
        self.next_index = index + 1;
        self.last_frame_ns = Some(now_ns);
        index
    }
}

/// Reads the data port and publishes each decoded frame, until shutdown
/// (`None`) or device loss.
fn stream(
    data: &mut TTYPort,
    settings: &UartSettings,
    decoder: &mut TlvStreamDecoder,
    publisher: &mut dimrad_ipc::port::FramePublisher<PointCloudFrame>,
    state: &mut StreamState,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Option<DeviceLost> {
    let mut buf = [0u8; 4096];
    let mut last_data = Instant::now();
    let mut meter = AllocationMeter::new(publisher);
    loop {
        if should_stop(options, summary) {
            return None;
        }
        meter.begin(summary.frames_published);
        // Poll first: serialport reports a read timeout as a freshly
        // allocated io::Error, which the per-frame path must not do.
        match dimrad_ipc::runtime::wait_readable(data, POLL_INTERVAL) {
            Ok(true) => {}
            Ok(false) => {
                if last_data.elapsed() > settings.data_timeout() {
                    return Some(DeviceLost::Silent {
                        port: settings.data_port.display().to_string(),
                        silent_ms: settings.data_timeout_ms,
                    });
                }
                meter.end(summary);
                continue;
            }
            Err(error) => return Some(io_lost(&settings.data_port, error)),
        }
        let read = match data.read(&mut buf) {
            Ok(0) => {
                return Some(DeviceLost::Eof {
                    port: settings.data_port.display().to_string(),
                })
            }
            Ok(n) => n,
            Err(error) if matches!(error.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                meter.end(summary);
                continue;
            }
            Err(error) => return Some(io_lost(&settings.data_port, error)),
        };
        last_data = Instant::now();
        let before = decoder.stats();
        decoder.push(&buf[..read], |frame| {
            let now_ns = monotonic_ns();
            let number = frame.header.frame_number;
            if let Some(last) = state.last_frame_number {
                state.frames_lost +=
                    u64::from(number.wrapping_sub(last).saturating_sub(1).min(1 << 16));
            }
            state.last_frame_number = Some(number);
            let frame_index = state.index_of(number, now_ns);
            let stats = decoder_stats_now(before, summary.reconnects, state.frames_lost);
            let meta = FrameMeta {
                source: SourceKind::Device,
                frame_index,
                t_ns: now_ns,
                acquisition_complete_ns: now_ns,
            };
            let result = publisher.publish(|out| fill_points(out, frame, &meta, stats));
            count_publish(summary, result);
        });
        let after = decoder.stats();
        summary.uart_bytes_in = after.bytes_in;
        summary.uart_skipped_bytes = after.skipped_bytes;
        summary.uart_malformed_frames = after.malformed_frames;
        summary.uart_frames_lost = state.frames_lost;
        meter.end(summary);
    }
}

/// The stream counters a frame carries: the decoder's counts before the
/// chunk that completed it.
fn decoder_stats_now(
    stats: dimrad_core::tlv::DecoderStats,
    reconnects: u64,
    frames_lost: u64,
) -> UartStreamStats {
    UartStreamStats {
        bytes_in: stats.bytes_in,
        skipped_bytes: stats.skipped_bytes,
        malformed_frames: stats.malformed_frames,
        frames_lost,
        reconnects,
    }
}
