//! The consumer API of DimRad: stair events from the running system.
//!
//! A consumer — a prosthesis controller, a logger, a display — opens
//! [`StairEvents`] with the deployment's [`IpcSettings`] and receives one
//! [`StairEvent`] per radar frame: status, initial/enhanced/fused depth
//! and height, the corner pair, the distance to the first riser, γ, the
//! radar height, the gait phase and the latency trace (docs/running.md).
//!
//! Events are copied out of shared memory (232 bytes) with
//! [`Stage::ConsumerReceive`] stamped, so a consumer keeps them as long as it
//! likes without holding the system's memory. A slow consumer loses its
//! oldest events ([`StairEvents::events_lost`]) and never delays the worker
//! or any other consumer.
//!
//! ```no_run
//! use core::time::Duration;
//! use dimrad_client::{IpcSettings, StairEvents, StairStatus};
//!
//! let events = StairEvents::open(&IpcSettings::default(), "my-controller")?;
//! while let Some(event) = events.receive_timeout(Duration::from_secs(1))? {
//!     if event.stair_status() == Some(StairStatus::Stairs) {
//!         let (depth_cm, height_cm) = event.fused.get().unwrap_or_default();
//!         println!("stairs {depth_cm:.1} × {height_cm:.1} cm, riser at {:.2} m",
//!                  event.distance_to_riser_m);
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! In a caller's own WaitSet: attach [`StairEvents::listener`] (receiving
//! takes `&self`, so the attachment can stay), and on each wake-up call
//! [`StairEvents::try_receive`] until it returns `None` (it also takes the
//! wake-ups, so the WaitSet does not fire again for them).
//!
//! On another machine, through `dimrad-bridge`: `remote::RemoteStairEvents`
//! (the `remote` cargo feature) offers the same calls over zenoh; [`wire`]
//! is what the bridge publishes, [`view`] how events are shown.

pub mod layout;
#[cfg(feature = "remote")]
pub mod remote;
pub mod view;
pub mod wire;

use core::time::Duration;
use std::time::Instant;

use dimrad_ipc::port::{FrameSubscriber, PortError, ReceiveFrameError, WakeSource};
use dimrad_ipc::{Ipc, IpcOpenError};
use thiserror::Error;

pub use dimrad_ipc::events::{
    CornerMsg, ImuFault, RadarFault, StairDimensionsMsg, StairEvent, StairStatus, TrackStatus,
    GAIT_UNKNOWN,
};
pub use dimrad_ipc::payload::{Payload, GAIT_STANCE, GAIT_SWING};
pub use dimrad_ipc::trace::{LatencyTrace, Stage};
pub use dimrad_ipc::IpcSettings;

/// Why [`StairEvents`] could not connect.
#[derive(Debug, Error)]
pub enum ConnectError {
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Node(#[from] IpcOpenError),
    /// The running system publishes another layout of the event than this
    /// consumer was built for.
    #[error(
        "the running system's stair events have layout version {found}, this consumer was \
         built for version {expected}: rebuild the consumer against the same DimRad version"
    )]
    LayoutMismatch {
        /// [`StairEvent`]'s layout version in this build.
        expected: u32,
        /// The service's version.
        found: String,
    },
    /// The service exists with another type or size under the same name.
    #[error(
        "the stair-event service {service:?} exists with another payload type or size than \
         this consumer's: rebuild the consumer against the same DimRad version, or stop the \
         other program that holds the service"
    )]
    IncompatibleType {
        /// The service.
        service: String,
    },
    /// Any other failure to open the service.
    #[error(transparent)]
    Port(PortError),
}

impl From<PortError> for ConnectError {
    fn from(error: PortError) -> Self {
        match error {
            PortError::LayoutVersionMismatch {
                expected, found, ..
            } => Self::LayoutMismatch { expected, found },
            PortError::IncompatibleTypes { service, .. } => Self::IncompatibleType { service },
            error => Self::Port(error),
        }
    }
}

/// Why receiving failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum EventReceiveError {
    /// An event of another layout version arrived.
    #[error(
        "a stair event of layout version {found} arrived, this consumer was built for \
         {expected}: rebuild the consumer against the same DimRad version"
    )]
    LayoutMismatch {
        /// This build's version.
        expected: u32,
        /// The event's version.
        found: u32,
    },
    /// iceoryx2 failed to receive or to wait.
    #[error(transparent)]
    Transport(ReceiveFrameError),
}

impl From<ReceiveFrameError> for EventReceiveError {
    fn from(error: ReceiveFrameError) -> Self {
        match error {
            ReceiveFrameError::LayoutVersion { expected, found } => {
                Self::LayoutMismatch { expected, found }
            }
            error => Self::Transport(error),
        }
    }
}

/// A subscription to the running system's stair events.
#[derive(Debug)]
pub struct StairEvents {
    subscriber: FrameSubscriber<StairEvent>,
    /// The node this consumer made for itself (dropped after the port).
    _own_node: Option<Ipc>,
}

impl StairEvents {
    /// Creates the iceoryx2 node `node_name` for this consumer and
    /// subscribes to `{prefix}/stairs/events`.
    pub fn open(settings: &IpcSettings, node_name: &str) -> Result<Self, ConnectError> {
        let ipc = Ipc::open(settings, node_name)?;
        let subscriber = ipc.subscriber::<StairEvent>()?;
        Ok(Self {
            subscriber,
            _own_node: Some(ipc),
        })
    }

    /// Subscribes through a node the caller already has.
    pub fn with_node(ipc: &Ipc) -> Result<Self, ConnectError> {
        Ok(Self {
            subscriber: ipc.subscriber::<StairEvent>()?,
            _own_node: None,
        })
    }

    /// The next event if one is queued; never waits.
    pub fn try_receive(&self) -> Result<Option<StairEvent>, EventReceiveError> {
        self.subscriber.clear_wakeups()?;
        Ok(self.subscriber.receive()?.map(|sample| {
            let mut event = *sample;
            event
                .header
                .trace
                .stamp(Stage::ConsumerReceive, sample.received_ns());
            event
        }))
    }

    /// The next event, waiting up to `timeout` for one; `None` when none came.
    pub fn receive_timeout(
        &self,
        timeout: Duration,
    ) -> Result<Option<StairEvent>, EventReceiveError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(event) = self.try_receive()? {
                return Ok(Some(event));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.subscriber.wait(left)?;
        }
    }

    /// The next event, waiting as long as it takes.
    pub fn receive(&self) -> Result<StairEvent, EventReceiveError> {
        loop {
            if let Some(event) = self.receive_timeout(Duration::from_secs(3600))? {
                return Ok(event);
            }
        }
    }

    /// What to attach to a caller's WaitSet (it wakes when events arrive;
    /// call [`StairEvents::try_receive`] until `None` after each wake-up).
    pub fn wake_source(&self) -> &WakeSource {
        self.subscriber.wake_source()
    }

    /// Events this consumer missed because it read too slowly.
    pub fn events_lost(&self) -> u64 {
        self.subscriber.frames_lost()
    }
}
