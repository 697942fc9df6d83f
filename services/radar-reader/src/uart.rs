//! The `uart` source: the IWR1642 demo's CLI handshake, then its TLV
//! point-cloud frames from the data port.

use std::io::{ErrorKind, Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::{
    DecoderLimits, DecoderStats, FrameNumbering, Numbered, NumberingStats, TlvStreamDecoder,
};
use dimrad_ipc::payload::{check_point_capacity, PointCloudFrame, SourceKind, UartStreamStats};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::Ipc;
use serialport::{SerialPort, TTYPort};
use thiserror::Error;

use crate::common::{
    count_publish, should_stop, AllocationMeter, HandshakeError, ReaderError, ResumePoint,
    RunOptions, RunSummary,
};
use crate::frames::{fill_points, FrameMeta};
use crate::settings::{RadarReaderSettings, UartSettings};

/// The demo's prompt, which precedes the echo of each line.
const PROMPT: &str = "mmwDemo:/>";
/// How long one read of a port may block (bounds the shutdown latency).
const POLL_INTERVAL: Duration = Duration::from_millis(20);

/// A connection failure that a reconnect may cure.
#[derive(Debug, Error)]
enum DeviceLost {
    #[error("cannot open {port}: {source}")]
    Open {
        port: String,
        #[source]
        source: serialport::Error,
    },
    #[error("{port}: {source}")]
    Io {
        port: String,
        #[source]
        source: std::io::Error,
    },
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
            source: error,
        })
}

fn io_lost(path: &Path, error: std::io::Error) -> DeviceLost {
    DeviceLost::Io {
        port: path.display().to_string(),
        source: error,
    }
}

/// Sends every command line of the configuration, one at a time, and
/// waits for the device's answer to that line: the port is drained before
/// each line, and only a `Done` or error after the line's own echo counts
/// (a late answer to an earlier line, or a previous reader's, is not taken
/// for this one's).
fn configure(
    cli: &mut TTYPort,
    settings: &UartSettings,
    radar: &RadarConfig,
    cfg_file: &str,
) -> Result<(), Failure> {
    let port = &settings.cli_port;
    for line in radar.commands() {
        let command = line.text.trim();
        if command.is_empty() || command.starts_with('%') {
            continue;
        }
        // Whatever the device printed before (banner, prompt, a late
        // answer) is not an answer to this line.
        let _ = cli.clear(serialport::ClearBuffer::Input);
        cli.write_all(command.as_bytes())
            .and_then(|()| cli.write_all(b"\n"))
            .map_err(|error| Failure::Lost(io_lost(port, error)))?;
        let reply = wait_reply(cli, command, settings.reply_timeout())
            .map_err(|error| Failure::Lost(io_lost(port, error)))?;
        let (file, command) = (cfg_file.to_owned(), command.to_owned());
        let (timeout_ms, port) = (settings.reply_timeout_ms, port.display().to_string());
        let error = match reply {
            Reply::Done => continue,
            Reply::Rejected(reply) => HandshakeError::Rejected {
                file,
                line: line.line,
                command,
                reply,
            },
            Reply::Silent => HandshakeError::Silent {
                file,
                line: line.line,
                command,
                timeout_ms,
                port,
            },
            Reply::Garbled(received) => HandshakeError::Garbled {
                file,
                line: line.line,
                command,
                timeout_ms,
                port,
                received,
            },
        };
        return Err(Failure::Fatal(error));
    }
    Ok(())
}

/// How the device answered one CLI line.
enum Reply {
    /// `Done` after the echo.
    Done,
    /// An error line after the echo.
    Rejected(String),
    /// No text at all within the timeout (prompts and blank lines aside),
    /// or the echo without an answer.
    Silent,
    /// Text, but neither the echo nor an answer: the first of it.
    Garbled(String),
}

/// Most characters of unrecognised output a [`Reply::Garbled`] keeps.
const GARBLED_SAMPLE_CHARS: usize = 48;

/// The text of one CLI output line: prompts, spaces and control characters
/// around it removed.
fn cli_text(line: &str) -> &str {
    let mut text = line.trim_matches(|c: char| c.is_whitespace() || c.is_control());
    while let Some(rest) = text.strip_prefix(PROMPT) {
        text = rest.trim();
    }
    text
}

/// Whether `text` is the device's echo of `command` (whitespace aside).
fn is_echo(text: &str, command: &str) -> bool {
    text.split_whitespace().eq(command.split_whitespace())
}

/// Reads CLI output until the answer to `command` — `Done` or an error
/// line after its echo — or the timeout.
fn wait_reply(cli: &mut TTYPort, command: &str, timeout: Duration) -> std::io::Result<Reply> {
    let deadline = Instant::now() + timeout;
    let mut buf = [0u8; 256];
    let mut pending = String::new();
    let mut echoed = false;
    let mut unrecognised = String::new();
    loop {
        while let Some(end) = pending.find('\n') {
            let line: String = pending.drain(..=end).collect();
            let text = cli_text(&line);
            if text.is_empty() {
                continue;
            }
            if !echoed {
                if is_echo(text, command) {
                    echoed = true;
                } else if text != "Done" && !is_error(text) {
                    // An answer before the echo belongs to an earlier line.
                    note(text, &mut unrecognised);
                }
                continue;
            }
            if text == "Done" {
                return Ok(Reply::Done);
            }
            if is_error(text) {
                return Ok(Reply::Rejected(text.to_owned()));
            }
        }
        if Instant::now() >= deadline {
            let rest = cli_text(&pending).to_owned();
            if !echoed && !rest.is_empty() {
                note(&rest, &mut unrecognised);
            }
            return Ok(if echoed || unrecognised.is_empty() {
                Reply::Silent
            } else {
                Reply::Garbled(unrecognised)
            });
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

/// Keeps the start of unrecognised CLI output for the error message.
fn note(text: &str, unrecognised: &mut String) {
    if unrecognised.chars().count() < GARBLED_SAMPLE_CHARS {
        if !unrecognised.is_empty() {
            unrecognised.push(' ');
        }
        unrecognised.extend(text.chars().take(GARBLED_SAMPLE_CHARS));
    }
}

/// Whether a CLI line is the demo's answer to a line it refused.
fn is_error(text: &str) -> bool {
    text.starts_with("Error") || text.contains("is not recognized as a CLI command")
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
    let mut state = StreamState::new(
        dimrad_core::clock::to_ns(radar.derived().frame_period_s),
        options.resume,
    );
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
        // Frames of the stream before this configuration (still in the
        // port's buffers) are not this stream's.
        let _ = data.clear(serialport::ClearBuffer::Input);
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
        state.new_configuration(monotonic_ns());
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
                let _ = cli.clear(serialport::ClearBuffer::Input);
                let _ = cli.write_all(b"sensorStop\n");
                let _ = wait_reply(&mut cli, "sensorStop", uart.reply_timeout());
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

/// The frame index of the UART stream: the device's numbers checked
/// against the time between frames ([`FrameNumbering`]), continued across
/// reconnects (skipping the frame periods the outage took, so that the
/// deadline monitor sees the gap) and after a restart of the reader (from
/// its [`ResumePoint`]).
#[derive(Debug)]
struct StreamState {
    numbering: FrameNumbering,
    /// When the last frame was accepted (CLOCK_MONOTONIC ns).
    last_frame_ns: Option<u64>,
    /// The configured frame period.
    frame_period_ns: u64,
    /// Where a restarted reader continues; applied to its first frame.
    resume: Option<ResumePoint>,
}

/// Frame periods of slack on top of the time since the last frame within
/// which a jump of the device's frame number counts as frames lost.
const JUMP_SLACK_FRAMES: u64 = 2;

impl StreamState {
    fn new(frame_period_ns: u64, resume: Option<ResumePoint>) -> Self {
        Self {
            numbering: FrameNumbering::starting_at(0),
            last_frame_ns: None,
            frame_period_ns: frame_period_ns.max(1),
            resume,
        }
    }

    /// Frame periods between `since_ns` and `now_ns`, rounded.
    fn periods_between(&self, since_ns: u64, now_ns: u64) -> u64 {
        (now_ns.saturating_sub(since_ns) + self.frame_period_ns / 2) / self.frame_period_ns
    }

    /// A new configuration (after a reconnect) numbers its frames from 1
    /// again: the next frame is not counted against the old numbers, and
    /// its index skips the frame periods since the last frame.
    fn new_configuration(&mut self, now_ns: u64) {
        let skipped = self.last_frame_ns.map_or(0, |last| {
            self.periods_between(last, now_ns).saturating_sub(1)
        });
        self.numbering.new_stream(skipped);
    }

    /// Numbers device frame `number`, taken at `now_ns`; `None`: a
    /// duplicate, dropped.
    fn number(&mut self, number: u32, now_ns: u64) -> Option<Numbered> {
        if let Some(resume) = self.resume.take() {
            self.numbering
                .skip_to(resume.first_index(now_ns, self.frame_period_ns));
        }
        let max_jump = match self.last_frame_ns {
            Some(last) => {
                now_ns.saturating_sub(last).div_ceil(self.frame_period_ns) + JUMP_SLACK_FRAMES
            }
            None => JUMP_SLACK_FRAMES,
        };
        let numbered = self.numbering.number(number, max_jump)?;
        self.last_frame_ns = Some(now_ns);
        Some(numbered)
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
        match dimrad_runtime::runtime::wait_readable(data, POLL_INTERVAL) {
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
            let Some(numbered) = state.number(frame.header.frame_number, now_ns) else {
                return;
            };
            let stats = uart_stream_stats(before, state.numbering.stats(), summary.reconnects);
            let meta = FrameMeta {
                source: SourceKind::Device,
                frame_index: numbered.index,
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
        count_numbering(summary, state.numbering.stats());
        meter.end(summary);
    }
}

/// The stream counters a frame carries: the decoder's counts before the
/// chunk that completed it, the numbering's up to the frame.
pub(crate) fn uart_stream_stats(
    decoder: DecoderStats,
    numbering: NumberingStats,
    reconnects: u64,
) -> UartStreamStats {
    UartStreamStats {
        bytes_in: decoder.bytes_in,
        skipped_bytes: decoder.skipped_bytes,
        malformed_frames: decoder.malformed_frames,
        frames_lost: numbering.frames_lost,
        frame_number_glitches: numbering.glitches,
        duplicate_frames: numbering.duplicates,
        reconnects,
    }
}

/// Copies the numbering's counters into the run's summary.
pub(crate) fn count_numbering(summary: &mut RunSummary, numbering: NumberingStats) {
    summary.uart_frames_lost = numbering.frames_lost;
    summary.uart_frame_number_glitches = numbering.glitches;
    summary.uart_duplicate_frames = numbering.duplicates;
}
