//! The `dca1000` source: the raw-mode UDP stream reassembled into frames and
//! published as raw cubes.

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use dimrad_core::dca1000::{AssemblerStats, FrameAssembler, RawFrameLayout};
use dimrad_core::radar_config::RadarConfig;
use dimrad_ipc::payload::{check_cube_capacity, CubeStreamStats, RadarCubeFrame, SourceKind};
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::Ipc;

use crate::common::{
    count_publish, should_stop, AllocationMeter, ReaderError, RunOptions, RunSummary,
};
use crate::frames::{fill_cube, FrameMeta};
use crate::settings::RadarReaderSettings;

/// Largest UDP datagram.
const MAX_DATAGRAM_BYTES: usize = 65_536;
/// How long one receive may block (bounds the shutdown latency).
const POLL_INTERVAL: Duration = Duration::from_millis(20);

fn stream_stats(stats: AssemblerStats, reconnects: u64) -> CubeStreamStats {
    CubeStreamStats {
        packets_received: stats.packets_received,
        packets_lost: stats.packets_lost,
        frames_complete: stats.frames_complete,
        frames_incomplete: stats.frames_incomplete,
        frames_without_data: stats.frames_without_data,
        malformed_datagrams: stats.malformed_datagrams,
        reconnects,
    }
}

/// Runs the DCA1000 source until shutdown; a socket that fails is opened
/// again with backoff.
pub(crate) fn run(
    ipc: &Ipc,
    radar: &RadarConfig,
    layout: RawFrameLayout,
    settings: &RadarReaderSettings,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let capacity = check_cube_capacity(layout)?;
    let dca = &settings.dca1000;
    let mut assembler =
        FrameAssembler::new(layout, dca.frame_slots).map_err(|error| ReaderError::Recording {
            path: "[radar_reader.dca1000] frame_slots".into(),
            source: std::io::Error::new(ErrorKind::InvalidInput, error),
        })?;
    let mut publisher = ipc.publisher::<RadarCubeFrame>(Stage::ReaderPublish)?;
    let mut datagram = vec![0u8; MAX_DATAGRAM_BYTES].into_boxed_slice();
    // A stream that pauses for two frame periods has ended (or stalled):
    // its open frames are finished as they are.
    let idle_flush = Duration::from_secs_f64(radar.derived().frame_period_s * 2.0);
    // The newest frame published: frames go out in acquisition order.
    let mut newest: Option<u64> = None;
    if let Some(resume) = options.resume {
        let period_ns = dimrad_core::clock::to_ns(radar.derived().frame_period_s);
        assembler.start_indices_at(resume.first_index(monotonic_ns(), period_ns));
    }
    let mut faults = FaultLog::new();
    let mut backoff = settings.reconnect.backoff();
    let mut opened_before = false;
    while !should_stop(options, summary) {
        let socket = match UdpSocket::bind(dca.bind).and_then(|socket| {
            socket.set_read_timeout(Some(POLL_INTERVAL))?;
            Ok(socket)
        }) {
            Ok(socket) => socket,
            Err(error) => {
                let delay = backoff.next_delay();
                tracing::warn!(
                    "cannot receive on {}: {error}; retrying in {delay:?}",
                    dca.bind
                );
                if !options.shutdown.sleep(delay) {
                    break;
                }
                continue;
            }
        };
        if opened_before {
            summary.reconnects += 1;
        }
        opened_before = true;
        backoff.reset();
        tracing::info!(
            "receiving raw frames ({layout}) on {} from {}",
            dca.bind,
            dca.source
        );
        let mut last_packet = Instant::now();
        let mut meter = AllocationMeter::new(&publisher);
        let error = loop {
            if should_stop(options, summary) {
                break None;
            }
            meter.begin(summary.frames_published);
            let received = match socket.recv_from(&mut datagram) {
                Ok((received, sender)) if is_source(sender, dca.source) => received,
                Ok(_) => {
                    summary.udp_foreign_datagrams += 1;
                    faults.report_if_due(summary);
                    meter.end(summary);
                    continue;
                }
                Err(error)
                    if matches!(
                        error.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                    ) =>
                {
                    if last_packet.elapsed() > idle_flush {
                        let stats = stream_stats(assembler.stats(), summary.reconnects);
                        assembler.flush(|frame| {
                            publish(&mut publisher, capacity, frame, stats, &mut newest, summary)
                        });
                        last_packet = Instant::now();
                    }
                    meter.end(summary);
                    faults.report_if_due(summary);
                    continue;
                }
                Err(error) => break Some(error),
            };
            last_packet = Instant::now();
            let stats = stream_stats(assembler.stats(), summary.reconnects);
            // A malformed datagram is counted by the assembler, never fatal.
            let _ = assembler.push_datagram(&datagram[..received], |frame| {
                publish(&mut publisher, capacity, frame, stats, &mut newest, summary)
            });
            let totals = assembler.stats();
            summary.udp_packets_received = totals.packets_received;
            summary.udp_packets_lost = totals.packets_lost;
            summary.frames_complete = totals.frames_complete;
            summary.frames_incomplete = totals.frames_incomplete;
            summary.udp_malformed_datagrams = totals.malformed_datagrams;
            summary.udp_frames_without_data = totals.frames_without_data;
            summary.udp_stream_restarts = totals.stream_restarts;
            summary.udp_implausible_packets = totals.implausible_packets;
            meter.end(summary);
            // At most one line per window, outside the measured path.
            faults.report_if_due(summary);
        };
        match error {
            None => break,
            Some(error) => {
                let delay = backoff.next_delay();
                tracing::error!(
                    "receiving on {} failed: {error}; reopening in {delay:?}",
                    dca.bind
                );
                drop(socket);
                if !options.shutdown.sleep(delay) {
                    break;
                }
            }
        }
    }
    let totals = assembler.stats();
    summary.frames_complete = totals.frames_complete;
    summary.frames_incomplete = totals.frames_incomplete;
    faults.report(summary);
    Ok(())
}

/// Whether a datagram from `sender` is the board's: `source`'s address, and
/// its port unless that is 0.
fn is_source(sender: SocketAddr, source: SocketAddr) -> bool {
    sender.ip() == source.ip() && (source.port() == 0 || sender.port() == source.port())
}

/// How often at most the stream's faults are logged.
const FAULT_LOG_WINDOW: Duration = Duration::from_secs(1);

/// The counters of stream faults the log reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct FaultCounts {
    frames_without_data: u64,
    stream_restarts: u64,
    malformed: u64,
    implausible: u64,
    foreign: u64,
}

impl FaultCounts {
    fn of(summary: &RunSummary) -> Self {
        Self {
            frames_without_data: summary.udp_frames_without_data,
            stream_restarts: summary.udp_stream_restarts,
            malformed: summary.udp_malformed_datagrams,
            implausible: summary.udp_implausible_packets,
            foreign: summary.udp_foreign_datagrams,
        }
    }
}

/// Logs the stream's faults at most once per [`FAULT_LOG_WINDOW`], as one
/// line with the counts of the window (a flood of bad datagrams is one
/// line a second, not one per datagram).
#[derive(Debug)]
struct FaultLog {
    reported: FaultCounts,
    reported_at: Instant,
}

impl FaultLog {
    fn new() -> Self {
        Self {
            reported: FaultCounts::default(),
            reported_at: Instant::now(),
        }
    }

    /// Logs the faults since the last line if the window has passed.
    fn report_if_due(&mut self, summary: &RunSummary) {
        if self.reported_at.elapsed() >= FAULT_LOG_WINDOW {
            self.report(summary);
        }
    }

    /// Logs the faults since the last line, if any.
    fn report(&mut self, summary: &RunSummary) {
        let now = FaultCounts::of(summary);
        if now == self.reported {
            return;
        }
        let before = std::mem::replace(&mut self.reported, now);
        let window_ms = self.reported_at.elapsed().as_millis() as u64;
        self.reported_at = Instant::now();
        tracing::warn!(
            window_ms,
            frames_without_data = now.frames_without_data - before.frames_without_data,
            stream_restarts = now.stream_restarts - before.stream_restarts,
            malformed_datagrams = now.malformed - before.malformed,
            implausible_packets = now.implausible - before.implausible,
            foreign_datagrams = now.foreign - before.foreign,
            "DCA1000 stream faults (frames without a packet are not published; after a \
             restart of the board frame indices continue)"
        );
    }
}

/// Publishes `frame` unless a newer one was published already: the
/// reassembler finishes a frame that lost packets only when its window
/// moves past it, after the newer frames that arrived whole, and a frame
/// out of order would reach the worker and every consumer after newer
/// ones. Such a frame is counted (`frames_out_of_order`), not published;
/// its index is then a gap the deadline monitor reports.
fn publish(
    publisher: &mut dimrad_ipc::port::FramePublisher<RadarCubeFrame>,
    capacity: dimrad_ipc::payload::CubeCapacity,
    frame: dimrad_core::dca1000::AssembledFrame<'_>,
    stats: CubeStreamStats,
    newest: &mut Option<u64>,
    summary: &mut RunSummary,
) {
    if newest.is_some_and(|newest| frame.index() <= newest) {
        summary.frames_out_of_order += 1;
        return;
    }
    *newest = Some(frame.index());
    let now_ns = monotonic_ns();
    let meta = FrameMeta {
        source: SourceKind::Dca1000,
        frame_index: frame.index(),
        t_ns: now_ns,
        acquisition_complete_ns: now_ns,
    };
    let result = publisher.publish(|out| {
        fill_cube(
            out,
            capacity,
            frame.bytes(),
            frame.missing_bytes(),
            &meta,
            stats,
        )
    });
    count_publish(summary, result);
}
