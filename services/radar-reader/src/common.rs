//! What every source's loop shares: the run's options and counters, the
//! errors it stops with, the allocation meter, counting a publish and the
//! stop rule.

use std::path::PathBuf;

use alloc_counter::allocations_on_this_thread;
use dimrad_core::radar_config::RawLayoutError;
use dimrad_ipc::payload::CapacityError;
use dimrad_ipc::port::{FramePublisher, PortError, PublishError};
use dimrad_ipc::{IpcOpenError, IpcSettings};
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::radar_cfg::RadarCfgError;
use serde::Serialize;
use thiserror::Error;

/// Frames published before the steady state begins (the first loans map
/// shared memory and warm the allocator's caches).
pub const WARMUP_FRAMES: u64 = 2;

/// Why the reader stopped with an error.
#[derive(Debug, Error)]
pub enum ReaderError {
    /// The radar configuration could not be read or is invalid.
    #[error(transparent)]
    RadarCfg(#[from] RadarCfgError),
    /// A replayed recording's `worker_state.bin` is malformed.
    #[error(transparent)]
    WorkerState(#[from] dimrad_recording::RecordingError),
    /// The configuration has no raw frame layout (real ADC output).
    #[error("{}: {source}", path.display())]
    RawLayout {
        /// The configuration file.
        path: PathBuf,
        /// Why.
        #[source]
        source: RawLayoutError,
    },
    /// The frames do not fit the payload capacities.
    #[error(transparent)]
    Capacity(#[from] CapacityError),
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Ipc(#[from] IpcOpenError),
    /// A service could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The device rejected the configuration or did not answer.
    #[error(transparent)]
    Handshake(#[from] HandshakeError),
    /// A recording could not be read.
    #[error("{}: {source}", path.display())]
    Recording {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The simulation of `[sim]` could not be set up.
    #[cfg(feature = "sim")]
    #[error("[sim]: {0}")]
    Sim(#[from] dimrad_sim::live::LiveSimError),
    /// The simulator was asked for in a build without it.
    #[error(
        "[radar_reader] source = \"sim\": this dimrad-radar-reader was built without its \
         simulator (cargo feature `sim`; build it with `--features sim`), use source uart, \
         dca1000 or replay"
    )]
    SimNotBuilt,
    /// An unpaced replay could not follow the worker's events.
    #[error("following the DSP worker's stair events: {0}")]
    Progress(#[from] dimrad_ipc::port::ReceiveFrameError),
    /// A replay was requested without a recording directory.
    #[error("source replay needs a recording directory ([radar_reader.replay] recording or --recording)")]
    NoRecording,
}

/// Counters of one run, printed as one JSON line when the reader stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RunSummary {
    /// Frames sent into shared memory.
    pub frames_published: u64,
    /// Frames that could not be published (no sample to loan).
    pub publish_errors: u64,
    /// Device reconnections (device loss, then configured again).
    pub reconnects: u64,
    /// Configuration handshakes completed.
    pub configurations: u64,
    /// Heap allocations on the per-frame path after [`WARMUP_FRAMES`],
    /// iceoryx2's own loan allocation excluded (counted apart).
    pub steady_state_allocations: u64,
    /// iceoryx2 0.10's per-loan allocations in the same span.
    pub iceoryx2_loan_allocations: u64,
    /// UART: bytes read from the data port.
    pub uart_bytes_in: u64,
    /// UART: bytes skipped while resynchronising.
    pub uart_skipped_bytes: u64,
    /// UART: frames rejected as malformed.
    pub uart_malformed_frames: u64,
    /// UART: frames missing from the device's frame numbers.
    pub uart_frames_lost: u64,
    /// UART: frames whose device frame number no plausible jump explains
    /// (published with the next index, not counted as lost).
    pub uart_frame_number_glitches: u64,
    /// UART: frames dropped for repeating the previous frame's number.
    pub uart_duplicate_frames: u64,
    /// DCA1000: packets received.
    pub udp_packets_received: u64,
    /// DCA1000: packets lost.
    pub udp_packets_lost: u64,
    /// DCA1000: frames published with every byte.
    pub frames_complete: u64,
    /// DCA1000: frames published with bytes missing.
    pub frames_incomplete: u64,
    /// DCA1000: datagrams that were not raw-mode packets.
    pub udp_malformed_datagrams: u64,
    /// DCA1000: datagrams from another sender than `[radar_reader.dca1000]
    /// source` (dropped).
    pub udp_foreign_datagrams: u64,
    /// DCA1000: packets whose sequence number or byte count lay outside
    /// the stream's window (dropped unless the next ones confirmed them).
    pub udp_implausible_packets: u64,
    /// DCA1000: frames that received no packet at all (not published: the
    /// gap shows in the frame indices).
    pub udp_frames_without_data: u64,
    /// DCA1000: times the board's stream started over at byte count 0.
    pub udp_stream_restarts: u64,
    /// DCA1000: frames finished after a newer frame had been published
    /// (an incomplete frame the window moved past): not published, so
    /// that frames go out in order.
    pub frames_out_of_order: u64,
    /// Replay: bytes of a partial last frame that were ignored.
    pub replay_trailing_bytes: u64,
    /// Unpaced replay: waits for the worker that gave up after its stall
    /// timeout (the frames published then may be lost, and are counted by
    /// the worker).
    pub backpressure_stalls: u64,
}

/// Measures the per-frame path's allocations once the warm-up is over.
#[derive(Debug)]
pub(crate) struct AllocationMeter {
    start: u64,
    frames_at_start: u64,
    /// The transport's own allocations per published frame.
    per_publish: u64,
}

impl AllocationMeter {
    /// A meter for frames sent by `publisher`.
    pub(crate) fn new<T: dimrad_ipc::payload::Payload>(publisher: &FramePublisher<T>) -> Self {
        Self {
            start: 0,
            frames_at_start: 0,
            per_publish: publisher.allocations_per_publish(),
        }
    }

    /// Marks the start of one turn of the per-frame loop.
    pub(crate) fn begin(&mut self, frames_published: u64) {
        self.start = allocations_on_this_thread();
        self.frames_at_start = frames_published;
    }

    /// Adds the turn that began at [`AllocationMeter::begin`] to `summary`.
    pub(crate) fn end(&self, summary: &mut RunSummary) {
        if self.frames_at_start < WARMUP_FRAMES {
            return;
        }
        let allocations = allocations_on_this_thread() - self.start;
        let loans = (summary.frames_published - self.frames_at_start) * self.per_publish;
        let loans = loans.min(allocations);
        summary.iceoryx2_loan_allocations += loans;
        summary.steady_state_allocations += allocations - loans;
    }
}

/// Counts a publish result into `summary`; a failed publish is logged (not
/// on the per-frame path: it is already an error).
pub(crate) fn count_publish(summary: &mut RunSummary, result: Result<u64, PublishError>) {
    match result {
        Ok(_) => summary.frames_published += 1,
        Err(PublishError::Notify(error)) => {
            summary.frames_published += 1;
            tracing::warn!("frame sent, but the wake-up event failed: {error}");
        }
        Err(error) => {
            summary.publish_errors += 1;
            tracing::error!("frame dropped: {error}");
        }
    }
}

/// Everything [`run`] needs besides the settings.
#[derive(Debug)]
pub struct RunOptions {
    /// iceoryx2 configuration and service prefix.
    pub ipc: IpcSettings,
    /// Raised by SIGINT/SIGTERM.
    pub shutdown: Shutdown,
    /// Stop after this many published frames (0: run until shut down).
    pub max_frames: u64,
    /// Sensor-clock time (ns) of a replay's or simulation's t = 0; `None`:
    /// now. A simulation publishes frame t when CLOCK_MONOTONIC reaches it.
    pub clock_origin_ns: Option<u64>,
    /// A restarted reader: where the system was when the previous reader
    /// died (`dimrad run` passes it on a restart); `None` on a first start.
    pub resume: Option<ResumePoint>,
}

/// Where a restarted reader continues (docs/sensors.md, "Frame indices"):
/// the latest stair event the supervisor saw before the restart. Frame
/// indices go on after it, skipping every frame period since, so that
/// they never go back, no frame is published twice, and the frames the
/// restart missed are a gap the deadline monitor reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResumePoint {
    /// The frame index of that event.
    pub after_frame: u64,
    /// CLOCK_MONOTONIC ns when the supervisor received it.
    pub seen_ns: u64,
}

impl ResumePoint {
    /// The lowest index a frame taken (or due) at CLOCK_MONOTONIC `now_ns`
    /// may get, at `period_ns` per frame: after the event's frame and one
    /// more per whole period since it was seen (the frames the old reader
    /// may have published after it were due in that time).
    pub fn first_index(&self, now_ns: u64, period_ns: u64) -> u64 {
        self.after_frame + 1 + now_ns.saturating_sub(self.seen_ns) / period_ns.max(1)
    }
}

/// Whether the run should stop: shutdown requested or the frame limit hit.
pub(crate) fn should_stop(options: &RunOptions, summary: &RunSummary) -> bool {
    options.shutdown.is_requested()
        || (options.max_frames > 0 && summary.frames_published >= options.max_frames)
}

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
    /// The device answered with text that is neither the echo of the line
    /// nor an answer.
    #[error("{file}:{line}: the answer to `{command}` on {port} is not the demo's CLI (no echo of the line within {timeout_ms} ms; received {received:?}): check the baud rate and that no other program uses the port")]
    Garbled {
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
        /// The first of what arrived (lossy UTF-8).
        received: String,
    },
}
