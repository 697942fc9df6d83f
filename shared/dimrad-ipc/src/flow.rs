//! Backpressure for unpaced replays: a reader that replays a recording as
//! fast as it can (`--no-pace`) would overrun the DSP worker's subscriber
//! buffers (4 radar frames, 64 IMU samples; iceoryx2's safe overflow then
//! drops the oldest), so it publishes an item only once the worker has
//! caught up to within a lead of its time. The worker's progress is the
//! sensor-clock time of its latest stair event (`stairs/events`); readers
//! and worker share one clock origin.
//!
//! Paced replays and live sources never wait on the worker: they keep real
//! time, and a frame the worker could not take is counted as lost.
//!
//! ```no_run
//! # use dimrad_ipc::{Ipc, IpcSettings, flow::WorkerProgress, runtime::Shutdown};
//! # use std::time::Duration;
//! # fn demo(ipc: &Ipc, origin_ns: u64, shutdown: &Shutdown) -> Result<(), Box<dyn std::error::Error>> {
//! let mut progress = WorkerProgress::open(ipc, origin_ns, Duration::from_secs(2))?;
//! // Frame at origin + 300 ms: published once the worker's events reach
//! // origin + 100 ms (a lead of 200 ms).
//! progress.wait_until_due(origin_ns + 300_000_000, 200_000_000, shutdown)?;
//! # Ok(()) }
//! ```

use std::time::{Duration, Instant};

use crate::events::StairEvent;
use crate::port::{FrameSubscriber, PortError, ReceiveFrameError};
use crate::runtime::Shutdown;
use crate::Ipc;

/// Longest single wait on the event listener, so that a shutdown request is
/// seen promptly.
const POLL: Duration = Duration::from_millis(50);

/// Where the DSP worker is, as seen through its stair events.
#[derive(Debug)]
pub struct WorkerProgress {
    events: FrameSubscriber<StairEvent>,
    /// Sensor-clock ns up to which the worker has published events (the
    /// clock origin before its first event).
    processed_ns: u64,
    /// The radar's frame period, from the latest event.
    frame_period_ns: Option<u64>,
    stall_timeout: Duration,
    stalls: u64,
    /// The last wait gave up and no event came since: do not wait again
    /// until the worker shows progress (a reader run without a worker
    /// waits once, not once per item).
    stalled: bool,
}

impl WorkerProgress {
    /// Subscribes to the stair events; `origin_ns` is the shared clock
    /// origin (the worker's progress before its first event). A wait that
    /// sees no new event for `stall_timeout` gives up (see
    /// [`WorkerProgress::stalls`]): a worker that died with frames in its
    /// buffer never catches up, and its restart must not deadlock the replay.
    pub fn open(ipc: &Ipc, origin_ns: u64, stall_timeout: Duration) -> Result<Self, PortError> {
        Ok(Self {
            events: ipc.subscriber::<StairEvent>()?,
            processed_ns: origin_ns,
            frame_period_ns: None,
            stall_timeout,
            stalls: 0,
            stalled: false,
        })
    }

    /// Takes the events that arrived; true if the worker moved on.
    fn update(&mut self) -> Result<bool, ReceiveFrameError> {
        let before = self.processed_ns;
        while let Some(event) = self.events.receive()? {
            self.processed_ns = self.processed_ns.max(event.header.t_ns);
            self.frame_period_ns = Some(event.frame_period_ns);
        }
        let moved = self.processed_ns > before;
        if moved {
            self.stalled = false;
        }
        Ok(moved)
    }

    /// Waits until an item taken at `t_ns` may be published: the worker's
    /// latest event is at most `lead_ns` older. Returns false on shutdown.
    /// After a wait that gave up, returns at once until the worker's next
    /// event. Allocation-free.
    pub fn wait_until_due(
        &mut self,
        t_ns: u64,
        lead_ns: u64,
        shutdown: &Shutdown,
    ) -> Result<bool, ReceiveFrameError> {
        self.update()?;
        let mut last_progress = Instant::now();
        while !self.stalled && t_ns > self.processed_ns.saturating_add(lead_ns) {
            if shutdown.is_requested() {
                return Ok(false);
            }
            if last_progress.elapsed() >= self.stall_timeout {
                self.stalls += 1;
                self.stalled = true;
                tracing::warn!(
                    t_ns,
                    processed_ns = self.processed_ns,
                    "the DSP worker made no progress for {} ms: publishing without waiting until it does (frames may be lost, and are counted)",
                    self.stall_timeout.as_millis()
                );
                return Ok(true);
            }
            self.events.wait(POLL)?;
            if self.update()? {
                last_progress = Instant::now();
            }
        }
        Ok(!shutdown.is_requested())
    }

    /// Waits until the worker has published no event for `quiet`: at the
    /// end of a replay, its last items are then taken and the publisher
    /// may go (iceoryx2 drops a departed publisher's unread samples).
    pub fn wait_until_quiet(
        &mut self,
        quiet: Duration,
        shutdown: &Shutdown,
    ) -> Result<(), ReceiveFrameError> {
        let mut last_progress = Instant::now();
        while last_progress.elapsed() < quiet && !shutdown.is_requested() {
            self.events.wait(POLL)?;
            if self.update()? {
                last_progress = Instant::now();
            }
        }
        Ok(())
    }

    /// The radar's frame period (ns) the worker's events carry, once one
    /// arrived.
    pub fn frame_period_ns(&self) -> Option<u64> {
        self.frame_period_ns
    }

    /// Waits that gave up after the stall timeout.
    pub fn stalls(&self) -> u64 {
        self.stalls
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::Stage;
    use crate::IpcSettings;

    fn ipc(test: &str) -> Ipc {
        Ipc::open(
            &IpcSettings::isolated(&format!("t-flow-{test}")),
            "flow-test",
        )
        .unwrap()
    }

    #[test]
    fn items_wait_for_the_worker_and_a_stall_is_waited_for_once() {
        let ipc = ipc("stall");
        let shutdown = Shutdown::new();
        let mut progress = WorkerProgress::open(&ipc, 1_000, Duration::from_millis(100)).unwrap();
        // Within the lead of the origin: at once.
        assert!(progress.wait_until_due(1_500, 500, &shutdown).unwrap());
        assert_eq!(progress.stalls(), 0);
        // Beyond it, with no worker: one wait of the stall timeout, then none.
        let start = Instant::now();
        assert!(progress.wait_until_due(5_000, 500, &shutdown).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        let start = Instant::now();
        assert!(progress.wait_until_due(9_000, 500, &shutdown).unwrap());
        assert!(start.elapsed() < Duration::from_millis(100));
        assert_eq!(progress.stalls(), 1);
        // An event moves the worker's progress and waiting resumes.
        let mut events = ipc.publisher::<StairEvent>(Stage::EventPublish).unwrap();
        events
            .publish(|event| {
                event.header.t_ns = 8_800;
                event.frame_period_ns = 100;
            })
            .unwrap();
        assert!(progress.wait_until_due(9_000, 500, &shutdown).unwrap());
        assert_eq!(progress.frame_period_ns(), Some(100));
        let start = Instant::now();
        assert!(progress.wait_until_due(20_000, 500, &shutdown).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        assert_eq!(progress.stalls(), 2);
    }
}
