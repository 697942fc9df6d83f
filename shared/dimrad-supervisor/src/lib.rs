//! Starting and supervising DimRad's service processes, as `dimrad run`
//! and the latency bench do: the settings checked before anything starts
//! ([`check_settings`]), the deployment claimed and what crashed processes
//! left cleaned ([`claim_deployment`], [`clean_up_after_crashes`]), the four
//! services started in order ([`start_system`]) and watched, restarted and
//! stopped ([`Supervisor`]). The service binaries sit next to the running
//! executable ([`binaries`]).

pub mod binaries;
mod cleanup;
mod plan;
mod supervisor;
mod system;

pub use cleanup::{claim_deployment, clean_up_after_crashes, open_after_cleanup};
pub use supervisor::{ChildSpec, OnSuccess, Supervisor};
pub use system::{
    check_settings, start_system, CheckedSettings, RunTuning, Source, StartedSystem, SystemSource,
};
