//! `dimrad monitor [--json]`: the running system's stair events as a live
//! table, or as JSON lines.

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

use super::event_view::{event_json, table_header, table_row};
use super::ipc_args::IpcArgs;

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
    /// How long to wait for a running system to publish stair events, s.
    #[arg(long, default_value_t = 10.0, value_parser = super::common::wait_seconds)]
    pub wait_s: f64,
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
    events: &StairEvents,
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
        let Some(event) = events.receive_timeout(Duration::from_millis(100))? else {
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
    let format = if args.json {
        EventFormat::Json
    } else {
        EventFormat::Table
    };
    let start = Instant::now();
    let shown = show_events(&events, format, out, None, |shown| {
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
