//! `dimrad monitor [--json]`: the running system's stair events as a live
//! table, or as JSON lines.

use core::time::Duration;
use std::io::Write;
use std::time::Instant;

use dimrad_client::StairEvents;
use dimrad_ipc::runtime::Shutdown;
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
pub fn show_events(
    events: &StairEvents,
    format: EventFormat,
    out: &mut dyn Write,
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
    }
    Ok(shown)
}

/// Runs `dimrad monitor`.
pub fn run(args: &MonitorArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let settings = args.ipc.settings()?;
    let shutdown = Shutdown::install()?;
    let node = format!("dimrad-monitor-{}", std::process::id());
    let events = StairEvents::open(&settings, &node)?;
    let format = if args.json {
        EventFormat::Json
    } else {
        EventFormat::Table
    };
    let start = Instant::now();
    let shown = show_events(&events, format, out, |shown| {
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
