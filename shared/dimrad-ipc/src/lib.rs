//! DimRad's inter-process contract: the payload types every process
//! exchanges over iceoryx2 shared memory, the service names, node creation
//! from `config/iceoryx2.toml` and the per-frame latency trace. What a
//! service process does around it (real-time set-up, signals, logging,
//! command-line overrides) is dimrad-runtime.
//!
//! - [`events`]: the running system's outputs: stair events, targets,
//!   deadline misses and reports.
//! - [`housekeeping`]: dead-node cleanup and the services a run left.
//! - [`payload`]: `#[repr(C)]` frame types with compile-time capacities and
//!   layout versions; [`payload::check_cube_capacity`] checks a profile at
//!   start-up.
//! - [`trace`]: CLOCK_MONOTONIC stamps per pipeline [`trace::Stage`].
//! - [`Ipc`]: one process's node; [`Ipc::publisher`] and [`Ipc::subscriber`]
//!   open `{prefix}/{topic}` and its paired event service.
//! - [`Transport`]: shared memory (the default), or the copying Unix-socket
//!   transport the zero-copy design is measured against (built with the
//!   `unix-socket` feature only: the bench and the system tests enable it,
//!   the services do not).
//!
//! ```no_run
//! use core::time::Duration;
//! use dimrad_ipc::{payload::PointCloudFrame, trace::Stage, Ipc, IpcSettings};
//!
//! let settings = IpcSettings { service_prefix: "my-test".into(), ..IpcSettings::default() };
//! let ipc = Ipc::open(&settings, "consumer")?;
//! let mut frames = ipc.subscriber::<PointCloudFrame>()?;
//! if frames.wait(Duration::from_millis(200))? {
//!     while let Some(frame) = frames.receive()? {
//!         let hop = frame.header.trace.get_ns(Stage::ReaderPublish).map(|t| frame.received_ns() - t);
//!         println!("{} points, reader → me {hop:?} ns", frame.points().len());
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod code;
mod config;
mod error;
pub mod events;
pub mod flow;
pub mod housekeeping;
pub mod instance;
mod node;
pub mod payload;
#[cfg(feature = "unix-socket")]
mod pool;
pub mod port;
mod shm;
#[cfg(feature = "unix-socket")]
mod socket;
pub mod trace;
mod transport;
pub mod worker_state;

pub use config::{
    unique_service_prefix, IpcSettings, Transport, UnknownTransport, DEFAULT_ICEORYX2_CONFIG,
    DEFAULT_SERVICE_PREFIX,
};
pub use error::IpcOpenError;
pub use node::Ipc;
