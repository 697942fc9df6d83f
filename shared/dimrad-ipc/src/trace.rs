//! The per-frame latency trace: CLOCK_MONOTONIC stamps that every stage of
//! the pipeline adds to the frame it handles.
//!
//! ```
//! use dimrad_ipc::trace::{monotonic_ns, LatencyTrace, Stage};
//!
//! let mut trace = LatencyTrace::EMPTY;
//! trace.stamp(Stage::AcquisitionComplete, monotonic_ns());
//! trace.stamp_now(Stage::ReaderPublish);
//! let hop_ns = trace.between_ns(Stage::AcquisitionComplete, Stage::ReaderPublish);
//! assert!(hop_ns.is_some());
//! assert_eq!(trace.get_ns(Stage::ConsumerReceive), None);
//! ```

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::*;

/// Number of stages a [`LatencyTrace`] has room for.
pub const STAGE_COUNT: usize = 6;

/// A stage of the pipeline that stamps a frame; its value is the index of
/// its stamp in [`LatencyTrace::stamps_ns`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Stage {
    /// The sensor finished the frame: the last UART byte or UDP packet of the
    /// frame arrived at the reader (for replay and sim sources: the moment
    /// the frame became due).
    AcquisitionComplete = 0,
    /// The reader sent the frame into shared memory.
    ReaderPublish = 1,
    /// The DSP worker took the frame out of shared memory.
    WorkerReceive = 2,
    /// The worker's DSP chain and dimensioning finished.
    DspDone = 3,
    /// The worker published the stair event of the frame.
    EventPublish = 4,
    /// A consumer received the stair event.
    ConsumerReceive = 5,
}

impl Stage {
    /// Every stage in pipeline order.
    pub const ALL: [Stage; STAGE_COUNT] = [
        Stage::AcquisitionComplete,
        Stage::ReaderPublish,
        Stage::WorkerReceive,
        Stage::DspDone,
        Stage::EventPublish,
        Stage::ConsumerReceive,
    ];

    /// A short, stable name for tables and JSON keys.
    pub const fn name(self) -> &'static str {
        match self {
            Stage::AcquisitionComplete => "acquisition_complete",
            Stage::ReaderPublish => "reader_publish",
            Stage::WorkerReceive => "worker_receive",
            Stage::DspDone => "dsp_done",
            Stage::EventPublish => "event_publish",
            Stage::ConsumerReceive => "consumer_receive",
        }
    }
}

/// CLOCK_MONOTONIC stamps of one frame, one slot per [`Stage`]; 0 means the
/// stage has not stamped the frame (the clock never reads 0 after boot).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.LatencyTrace")]
pub struct LatencyTrace {
    /// Nanoseconds of CLOCK_MONOTONIC, indexed by `Stage as usize`.
    pub stamps_ns: [u64; STAGE_COUNT],
}

impl LatencyTrace {
    /// A trace that no stage has stamped yet.
    pub const EMPTY: LatencyTrace = LatencyTrace {
        stamps_ns: [0; STAGE_COUNT],
    };

    /// Records `t_ns` (CLOCK_MONOTONIC) for `stage`.
    pub fn stamp(&mut self, stage: Stage, t_ns: u64) {
        self.stamps_ns[stage as usize] = t_ns;
    }

    /// Records the current CLOCK_MONOTONIC time for `stage`.
    pub fn stamp_now(&mut self, stage: Stage) {
        self.stamp(stage, monotonic_ns());
    }

    /// The stamp of `stage`, if it has stamped the frame.
    pub fn get_ns(&self, stage: Stage) -> Option<u64> {
        Some(self.stamps_ns[stage as usize]).filter(|&t_ns| t_ns != 0)
    }

    /// Time from stage `from` to stage `to`, when both stamped the frame and
    /// `to` is not earlier.
    pub fn between_ns(&self, from: Stage, to: Stage) -> Option<u64> {
        self.get_ns(to)?.checked_sub(self.get_ns(from)?)
    }
}

/// Nanoseconds of CLOCK_MONOTONIC: the clock of every latency stamp and of
/// every live sensor's acquisition time. No allocation, no system-call
/// failure path (the call cannot fail for this clock on Linux).
pub fn monotonic_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec; CLOCK_MONOTONIC is always
    // supported on Linux, so the call only writes `now`.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
    now.tv_sec as u64 * 1_000_000_000 + now.tv_nsec as u64
}

/// The sensor-clock time (ns) of stream time `t_s` of a replay or a
/// simulation whose t = 0 is `origin_ns` (docs/ipc.md, "Clocks"); negative
/// times count as 0.
pub fn sensor_time_ns(origin_ns: u64, t_s: f64) -> u64 {
    origin_ns + dimrad_core::clock::to_ns(t_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_values_index_the_stamps_in_pipeline_order() {
        for (index, stage) in Stage::ALL.iter().enumerate() {
            assert_eq!(*stage as usize, index);
        }
    }

    #[test]
    fn the_clock_is_monotonic_and_non_zero() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(a > 0 && b >= a);
    }

    #[test]
    fn between_needs_both_stamps_in_order() {
        let mut trace = LatencyTrace::EMPTY;
        trace.stamp(Stage::WorkerReceive, 100);
        assert_eq!(
            trace.between_ns(Stage::ReaderPublish, Stage::WorkerReceive),
            None
        );
        trace.stamp(Stage::ReaderPublish, 40);
        assert_eq!(
            trace.between_ns(Stage::ReaderPublish, Stage::WorkerReceive),
            Some(60)
        );
        assert_eq!(
            trace.between_ns(Stage::WorkerReceive, Stage::ReaderPublish),
            None
        );
    }
}
