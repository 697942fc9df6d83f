//! What every DimRad process does around the inter-process contract
//! (dimrad-ipc): its real-time set-up ([`realtime`]: `mlockall`,
//! SCHED_FIFO priority and CPU affinity from `[realtime]` and
//! `[<service>.realtime]`), shutdown on SIGINT/SIGTERM, the `main` of a
//! service with its logging, reconnect backoff and pacing ([`runtime`]),
//! the `[ipc]` section with its command-line overrides ([`settings`]), the
//! start-up every service `main` calls ([`startup`]), and
//! the latency histogram of the deadline monitor and the bench ([`latency`]).
//! Consumers of the running system (dimrad-client) need none of it.

pub mod latency;
pub mod realtime;
pub mod runtime;
pub mod settings;
pub mod startup;
