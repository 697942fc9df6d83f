//! The real-time set-up of the bench's receiving ends: the consumer of a
//! pipeline run and the receiver of each reference stream make the set-up
//! of the pipeline's process that receives there (the consumer: the
//! prosthesis controller's; the cube and IMU streams: the DSP worker's;
//! the event streams: the controller's), as the peers make the senders'.
//! Each runs on a thread of its own, and its priority is not passed on
//! ([`Inheritance::NotInherited`]): the services, peers and probe threads
//! it starts begin with normal scheduling and make their own set-up, and
//! the bench's main thread (which starts the stress load) keeps the
//! scheduling it was started with.

use anyhow::Context;
use dimrad_runtime::realtime::{set_up_standing_in, Inheritance, RealtimeService};
use dimrad_settings::Settings;

/// Makes `service`'s real-time set-up on the calling thread, the receiving
/// end `name` of the bench (logged as `dimrad bench <name> (standing in
/// for <service>)`), from the bench's `settings`.
pub fn set_up_receiver(
    service: RealtimeService,
    name: &str,
    settings: &Settings,
) -> anyhow::Result<()> {
    set_up_standing_in(
        service,
        &format!("dimrad bench {name}"),
        &settings.realtime_settings(service)?,
        Inheritance::NotInherited,
    );
    Ok(())
}

/// Runs `receive` on a thread of its own named `name`, after
/// [`set_up_receiver`], and returns what it returned.
pub fn on_receiving_thread<T: Send>(
    service: RealtimeService,
    name: &str,
    settings: &Settings,
    receive: impl FnOnce() -> anyhow::Result<T> + Send,
) -> anyhow::Result<T> {
    std::thread::scope(|scope| {
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn_scoped(scope, || {
                set_up_receiver(service, name, settings)?;
                receive()
            })
            .with_context(|| format!("cannot start the bench's {name} thread"))?;
        thread
            .join()
            .map_err(|_| anyhow::anyhow!("the bench's {name} thread panicked"))?
    })
}
