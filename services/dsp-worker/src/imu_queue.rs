//! The IMU samples that arrived before the radar frame they belong to.
//!
//! The rule of `dimrad_pipeline::replay`: a frame acquired at t sees exactly
//! the IMU samples with t_s ≤ t. Live, a sample taken after the frame may
//! arrive before it; such samples wait here (preallocated, never grown)
//! until the frame has been processed.

use std::collections::VecDeque;

use dimrad_core::imu::ImuSample;
use dimrad_pipeline::FramePipeline;

/// Where queued samples go once their frame may see them: the chain (a
/// recorder in tests).
pub(crate) trait ImuSink {
    /// Takes the next IMU sample, in time order.
    fn take_imu(&mut self, sample: &ImuSample);
}

impl ImuSink for FramePipeline {
    fn take_imu(&mut self, sample: &ImuSample) {
        self.push_imu(sample);
    }
}

/// An IMU sample as it arrived: the chain's sample, and the reader's
/// index and sensor-clock time of it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QueuedSample {
    /// What the chain takes.
    pub(crate) sample: ImuSample,
    /// The reader's sample index.
    pub(crate) index: u64,
    /// Sensor-clock time, ns.
    pub(crate) t_ns: u64,
}

/// A bounded queue of IMU samples in time order.
#[derive(Debug)]
pub(crate) struct ImuQueue {
    samples: VecDeque<QueuedSample>,
    /// Samples handed to the chain before their frame because the queue
    /// was full (the radar stalled).
    fed_early: u64,
    /// The index and sensor-clock time of the last sample handed to the
    /// chain.
    last_fed: Option<(u64, u64)>,
}

impl ImuQueue {
    /// A queue for `capacity` samples, reserved now.
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            samples: VecDeque::with_capacity(capacity),
            fed_early: 0,
            last_fed: None,
        }
    }

    /// Queues `sample`; when full, the oldest goes to `sink` first.
    pub(crate) fn push(&mut self, sample: QueuedSample, sink: &mut impl ImuSink) {
        if self.samples.len() == self.samples.capacity() {
            if let Some(oldest) = self.samples.pop_front() {
                self.feed(&oldest, sink);
                self.fed_early += 1;
            }
        }
        self.samples.push_back(sample);
    }

    /// Hands `sink` every sample taken at or before `t_s`.
    pub(crate) fn feed_until(&mut self, t_s: f64, sink: &mut impl ImuSink) {
        while let Some(&queued) = self.samples.front() {
            if queued.sample.t_s > t_s {
                return;
            }
            self.feed(&queued, sink);
            self.samples.pop_front();
        }
    }

    fn feed(&mut self, queued: &QueuedSample, sink: &mut impl ImuSink) {
        sink.take_imu(&queued.sample);
        self.last_fed = Some((queued.index, queued.t_ns));
    }

    /// The index and sensor-clock time of the last sample handed to the
    /// chain, if any.
    pub(crate) fn last_fed(&self) -> Option<(u64, u64)> {
        self.last_fed
    }

    /// Whether a sample taken at or after `t_s` has arrived. IMU times
    /// strictly increase, so every sample the frame may see is then here:
    /// a frame acquired at the time of an IMU sample (200 Hz against 10 Hz
    /// on one clock: every frame) runs as soon as that sample arrives.
    pub(crate) fn has_reached(&self, t_s: f64) -> bool {
        self.samples
            .back()
            .is_some_and(|queued| queued.sample.t_s >= t_s)
    }

    /// Samples handed over early (queue full).
    pub(crate) fn fed_early(&self) -> u64 {
        self.fed_early
    }
}
