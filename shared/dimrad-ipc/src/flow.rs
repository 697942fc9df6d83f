//! Backpressure for unpaced replays: a reader that replays a recording as
//! fast as it can (`--no-pace`) would overrun the DSP worker's subscriber
//! buffers (4 radar frames, 64 IMU samples; iceoryx2's safe overflow then
//! drops the oldest), so it publishes an item only once the worker has
//! caught up to within a lead of its time. The worker's progress is the
//! sensor-clock time of its latest stair event (`stairs/events`); readers
//! and worker share one clock origin.
//!
//! A display that shows every event (`dimrad run`) publishes how far it has
//! shown them ([`DisplayProgress`]); once it has, the readers follow the
//! display instead, the slower of the two, so that an unpaced replay
//! loses no event in the display's subscriber buffer either, however
//! slowly the display writes (a pipe into a file, a loaded machine).
//!
//! Paced replays and live sources never wait on the worker: they keep real
//! time, and a frame the worker could not take is counted as lost.
//!
//! ```no_run
//! # use dimrad_ipc::{Ipc, IpcSettings, flow::WorkerProgress};
//! # use std::time::Duration;
//! # fn demo(ipc: &Ipc, origin_ns: u64, stop: &dyn Fn() -> bool) -> Result<(), Box<dyn std::error::Error>> {
//! let mut progress = WorkerProgress::open(ipc, origin_ns, Duration::from_secs(2))?;
//! // Frame at origin + 300 ms: published once the worker's events reach
//! // origin + 100 ms (a lead of 200 ms).
//! progress.wait_until_due(origin_ns + 300_000_000, 200_000_000, stop)?;
//! # Ok(()) }
//! ```

use std::time::{Duration, Instant};

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::*;

use crate::events::StairEvent;
use crate::node::Ipc;
use crate::payload::{impl_payload, FrameHeader};
use crate::port::{FrameSubscriber, PortError, ReceiveFrameError};

/// Longest single wait on the event listener, so that a shutdown request is
/// seen promptly.
const POLL: Duration = Duration::from_millis(50);

/// How far a display has shown the stair events: its `header.t_ns` is the
/// sensor-clock time of the latest event it has written out.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dimrad.DisplayProgress")]
pub struct DisplayProgress {
    /// `t_ns`: the latest event shown; `frame_index`: its frame.
    pub header: FrameHeader,
}

impl_payload!(DisplayProgress, version 1, topic "flow/display", buffer 16);

/// Where the DSP worker is, as seen through its stair events, and the
/// run's display, once it says how far it has shown them.
#[derive(Debug)]
pub struct WorkerProgress {
    events: FrameSubscriber<StairEvent>,
    display: FrameSubscriber<DisplayProgress>,
    /// Sensor-clock ns up to which the worker has published events (the
    /// clock origin before its first event).
    worker_ns: u64,
    /// Sensor-clock ns up to which the display has shown events, once it
    /// has said so.
    display_ns: Option<u64>,
    /// What the readers follow: the worker's progress, or the display's
    /// where that is behind.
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
            display: ipc.subscriber::<DisplayProgress>()?,
            worker_ns: origin_ns,
            display_ns: None,
            processed_ns: origin_ns,
            frame_period_ns: None,
            stall_timeout,
            stalls: 0,
            stalled: false,
        })
    }

    /// Takes the events and display progress that arrived; true if what
    /// the readers follow moved on.
    fn update(&mut self) -> Result<bool, ReceiveFrameError> {
        let before = self.processed_ns;
        while let Some(event) = self.events.receive()? {
            self.worker_ns = self.worker_ns.max(event.header.t_ns);
            self.frame_period_ns = Some(event.frame_period_ns);
        }
        while let Some(shown) = self.display.receive()? {
            let t_ns = shown.header.t_ns;
            self.display_ns = Some(self.display_ns.map_or(t_ns, |ns| ns.max(t_ns)));
        }
        let followed = self
            .display_ns
            .map_or(self.worker_ns, |display_ns| display_ns.min(self.worker_ns));
        // Down once, when a display first reports: from then on it counts.
        self.processed_ns = followed;
        let moved = self.processed_ns > before;
        if moved {
            self.stalled = false;
        }
        Ok(moved)
    }

    /// Waits until an item taken at `t_ns` may be published: the worker's
    /// latest event is at most `lead_ns` older. Returns false once `stop`
    /// says so (a shutdown was requested).
    /// After a wait that gave up, returns at once until the worker's next
    /// event. Allocation-free.
    pub fn wait_until_due(
        &mut self,
        t_ns: u64,
        lead_ns: u64,
        stop: &dyn Fn() -> bool,
    ) -> Result<bool, ReceiveFrameError> {
        self.update()?;
        let mut last_progress = Instant::now();
        while !self.stalled && t_ns > self.processed_ns.saturating_add(lead_ns) {
            if stop() {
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
            self.wait_for_news()?;
            if self.update()? {
                last_progress = Instant::now();
            }
        }
        Ok(!stop())
    }

    /// Waits until the worker has published no event for `quiet`: at the
    /// end of a replay, its last items are then taken and the publisher
    /// may go (iceoryx2 drops a departed publisher's unread samples), or
    /// until `stop` says so.
    pub fn wait_until_quiet(
        &mut self,
        quiet: Duration,
        stop: &dyn Fn() -> bool,
    ) -> Result<(), ReceiveFrameError> {
        let mut last_progress = Instant::now();
        while last_progress.elapsed() < quiet && !stop() {
            self.wait_for_news()?;
            if self.update()? {
                last_progress = Instant::now();
            }
        }
        Ok(())
    }

    /// Waits for an event, or a display's progress once it has shown one
    /// (it lags the events), at most [`POLL`].
    fn wait_for_news(&self) -> Result<bool, ReceiveFrameError> {
        if self.display_ns.is_some() {
            self.display.wait(POLL)
        } else {
            self.events.wait(POLL)
        }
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
        let running = || false;
        let mut progress = WorkerProgress::open(&ipc, 1_000, Duration::from_millis(100)).unwrap();
        // Within the lead of the origin: at once.
        assert!(progress.wait_until_due(1_500, 500, &running).unwrap());
        assert_eq!(progress.stalls(), 0);
        // Beyond it, with no worker: one wait of the stall timeout, then none.
        let start = Instant::now();
        assert!(progress.wait_until_due(5_000, 500, &running).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        let start = Instant::now();
        assert!(progress.wait_until_due(9_000, 500, &running).unwrap());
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
        assert!(progress.wait_until_due(9_000, 500, &running).unwrap());
        assert_eq!(progress.frame_period_ns(), Some(100));
        let start = Instant::now();
        assert!(progress.wait_until_due(20_000, 500, &running).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        assert_eq!(progress.stalls(), 2);
    }

    #[test]
    fn once_a_display_reports_its_progress_items_wait_for_it_too() {
        let ipc = ipc("display");
        let running = || false;
        let mut progress = WorkerProgress::open(&ipc, 0, Duration::from_millis(100)).unwrap();
        let mut events = ipc.publisher::<StairEvent>(Stage::EventPublish).unwrap();
        let mut display = ipc
            .publisher::<DisplayProgress>(Stage::EventPublish)
            .unwrap();
        let event_at = |events: &mut crate::port::FramePublisher<StairEvent>, t_ns| {
            events.publish(|event| event.header.t_ns = t_ns).unwrap();
        };
        event_at(&mut events, 1_000);
        // No display yet: the worker's progress counts.
        assert!(progress.wait_until_due(1_400, 500, &running).unwrap());
        display.publish(|shown| shown.header.t_ns = 200).unwrap();
        // The display is behind the worker: an item beyond its lead waits
        // (and gives up after the stall timeout).
        let start = Instant::now();
        assert!(progress.wait_until_due(1_400, 500, &running).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        assert_eq!(progress.stalls(), 1);
        // The display catches up: items within its lead go at once.
        display.publish(|shown| shown.header.t_ns = 1_000).unwrap();
        let start = Instant::now();
        assert!(progress.wait_until_due(1_400, 500, &running).unwrap());
        assert!(start.elapsed() < Duration::from_millis(100));
        // A display ahead of the worker (it cannot be, but never wait less
        // than for the worker): the worker's progress still counts.
        display.publish(|shown| shown.header.t_ns = 9_000).unwrap();
        let start = Instant::now();
        assert!(progress.wait_until_due(3_000, 500, &running).unwrap());
        assert!(start.elapsed() >= Duration::from_millis(100));
        assert_eq!(progress.stalls(), 2);
    }
}
