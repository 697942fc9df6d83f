//! `dimrad monitor [--json] [--remote ENDPOINT]`: the running system's
//! stair events as a live table, or as JSON lines; from this machine's
//! iceoryx2, or with `--remote` from a leg's bridge over zenoh.

use core::time::Duration;
use std::io::Write;
use std::time::Instant;

use anyhow::bail;
use dimrad_client::StairEvent;
use dimrad_client::StairEvents;
use dimrad_ipc::flow::DisplayProgress;
use dimrad_ipc::port::FramePublisher;
use dimrad_ipc::Ipc;
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};

use super::ipc_args::IpcArgs;
use dimrad_client::view::{event_json, table_header, table_row};

/// Arguments of `dimrad monitor`.
#[derive(Debug, clap::Args)]
pub struct MonitorArgs {
    /// Where the running system is.
    #[command(flatten)]
    pub ipc: IpcArgs,
    /// One JSON object per event (JSON Lines) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many events (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long, value_parser = f64_in(0.0..=MAX_DURATION_S))]
    pub duration_s: Option<f64>,
    /// How long to wait for a running system to publish stair events (with
    /// --remote: for its bridge to accept the connection), s.
    #[arg(long, default_value_t = 10.0, value_parser = super::common::wait_seconds)]
    pub wait_s: f64,
    /// Show the events of a leg on another machine, from its bridge at
    /// this zenoh endpoint (e.g. tcp/192.168.7.2:7447), instead of this
    /// machine's.
    #[cfg(feature = "remote")]
    #[arg(long, value_name = "ENDPOINT")]
    pub remote: Option<String>,
    /// The leg's id in the bridge's keys (default: [bridge] leg_id).
    #[cfg(feature = "remote")]
    #[arg(long, requires = "remote")]
    pub leg_id: Option<String>,
    /// Stamp each remote event's receipt with this machine's clock (only
    /// meaningful on the leg's own machine: the bench of the bridge hop).
    #[cfg(feature = "remote")]
    #[arg(long, requires = "remote")]
    pub stamp_receive: bool,
}

/// Where [`show_events`] takes the events from: this machine's iceoryx2
/// or a leg's bridge.
pub trait EventSource {
    /// The next event, waiting up to `timeout`.
    fn next_event(&self, timeout: Duration) -> anyhow::Result<Option<StairEvent>>;
    /// Events the display missed (read too slowly).
    fn events_lost(&self) -> u64;
}

impl EventSource for StairEvents {
    fn next_event(&self, timeout: Duration) -> anyhow::Result<Option<StairEvent>> {
        Ok(self.receive_timeout(timeout)?)
    }

    fn events_lost(&self) -> u64 {
        StairEvents::events_lost(self)
    }
}

#[cfg(feature = "remote")]
impl EventSource for dimrad_client::remote::RemoteStairEvents {
    fn next_event(&self, timeout: Duration) -> anyhow::Result<Option<StairEvent>> {
        Ok(self.receive_timeout(timeout)?)
    }

    fn events_lost(&self) -> u64 {
        dimrad_client::remote::RemoteStairEvents::events_lost(self)
    }
}

/// How the events are shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventFormat {
    /// A table with a header line.
    Table,
    /// JSON Lines.
    Json,
}

/// Prints events from `events` until `stop` says so; returns how many.
/// With `progress`, says after each event how far the display has got, so
/// that unpaced readers wait for it ([`dimrad_ipc::flow`]).
pub fn show_events(
    events: &dyn EventSource,
    format: EventFormat,
    out: &mut dyn Write,
    mut progress: Option<&mut FramePublisher<DisplayProgress>>,
    mut stop: impl FnMut(u64) -> bool,
) -> anyhow::Result<u64> {
    if format == EventFormat::Table {
        writeln!(out, "{}", table_header())?;
    }
    let mut shown = 0;
    while !stop(shown) {
        let Some(event) = events.next_event(Duration::from_millis(100))? else {
            continue;
        };
        let line = match format {
            EventFormat::Table => table_row(&event),
            EventFormat::Json => event_json(&event),
        };
        writeln!(out, "{line}")?;
        out.flush()?;
        shown += 1;
        if let Some(progress) = progress.as_deref_mut() {
            progress.publish(|shown| {
                shown.header.frame_index = event.header.frame_index;
                shown.header.t_ns = event.header.t_ns;
            })?;
        }
    }
    Ok(shown)
}

/// Runs `dimrad monitor`.
pub fn run(args: &MonitorArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    #[cfg(feature = "remote")]
    if let Some(endpoint) = &args.remote {
        return run_remote(args, endpoint, out, err);
    }
    let settings = args.ipc.settings()?;
    let shutdown = Shutdown::install()?;
    let ipc = Ipc::open(&settings, &format!("dimrad-monitor-{}", std::process::id()))?;
    let events = StairEvents::with_node(&ipc)?;
    let found =
        super::common::wait_for_publisher(&shutdown, Duration::from_secs_f64(args.wait_s), || {
            Ok(ipc.connections::<StairEvent>()?.publishers > 0)
        })?;
    if !found {
        bail!(
            "no running system publishes on {} (waited {} s): start `dimrad run` first, or \
             check --ipc-prefix (here {:?})",
            ipc.service_name::<StairEvent>(),
            args.wait_s,
            settings.service_prefix
        );
    }
    display(args, &events, &shutdown, out, err)
}

/// Shows the events of `events` as `args` say, until the count, the
/// duration or a signal ends it.
fn display(
    args: &MonitorArgs,
    events: &dyn EventSource,
    shutdown: &Shutdown,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let format = if args.json {
        EventFormat::Json
    } else {
        EventFormat::Table
    };
    let start = Instant::now();
    let shown = show_events(events, format, out, None, |shown| {
        shutdown.is_requested()
            || args.count.is_some_and(|count| shown >= count)
            || args
                .duration_s
                .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
    })?;
    writeln!(
        err,
        "{shown} events shown, {} missed (read too slowly)",
        events.events_lost()
    )?;
    Ok(())
}

/// `dimrad monitor --remote ENDPOINT`: the events of the leg whose bridge
/// listens at `endpoint`.
#[cfg(feature = "remote")]
fn run_remote(
    args: &MonitorArgs,
    endpoint: &str,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    use anyhow::Context;
    let leg_id = match &args.leg_id {
        Some(leg_id) => leg_id.clone(),
        None => args.ipc.load()?.settings.bridge.leg_id,
    };
    let shutdown = Shutdown::install()?;
    // As for a local system, wait up to --wait-s for the bridge to listen.
    let deadline = Instant::now() + Duration::from_secs_f64(args.wait_s);
    let mut events = loop {
        match dimrad_client::remote::RemoteStairEvents::connect(endpoint, &leg_id) {
            Ok(events) => break events,
            Err(_) if Instant::now() < deadline && !shutdown.is_requested() => {
                shutdown.sleep(Duration::from_millis(200));
            }
            Err(error) => {
                return Err(error).with_context(|| {
                    format!(
                        "connecting to the bridge at {endpoint} (waited {} s)",
                        args.wait_s
                    )
                })
            }
        }
    };
    if args.stamp_receive {
        events = events.stamping_receive();
    }
    tracing::info!(key = %events.key(), %endpoint, "showing a remote leg's events");
    display(args, &events, &shutdown, out, err)
}
