//! `dimrad run [--source sim|uart|dca1000|replay] [--recording DIR]
//! [--no-pace] [--json] [--bridge]`: starts the whole system — radar
//! reader, IMU reader, DSP worker, deadline monitor, and with `--bridge`
//! the bridge to other machines — supervises it, and shows the
//! stair events live until SIGINT/SIGTERM (or the end of a replay).

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::bail;
use dimrad_client::StairEvents;
use dimrad_ipc::flow::DisplayProgress;
use dimrad_ipc::trace::Stage;
use dimrad_ipc::Ipc;
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};
use dimrad_supervisor::{
    check_settings, claim_deployment, clean_up_after_crashes, open_after_cleanup, start_system,
    RunTuning, Source, StartedSystem, SystemSource,
};

use super::ipc_args::IpcArgs;
use super::monitor::{show_events, EventFormat};

/// Arguments of `dimrad run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Settings and where the services meet.
    #[command(flatten)]
    pub ipc: IpcArgs,
    /// The sensor source.
    #[arg(long, value_enum, default_value = "sim")]
    pub source: Source,
    /// The recording for --source replay.
    #[arg(long)]
    pub recording: Option<PathBuf>,
    /// Replay as fast as the readers can (default: at the recorded times).
    #[arg(long)]
    pub no_pace: bool,
    /// Events as JSON Lines instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The network's model file, "" for none (overrides [dsp_worker] model).
    #[arg(long)]
    pub model: Option<String>,
    /// Stop after this many seconds.
    #[arg(long, value_parser = f64_in(0.0..=MAX_DURATION_S))]
    pub duration_s: Option<f64>,
    /// Seed of the simulation (--source sim; overrides [sim] seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Also start the bridge to other machines (dimrad-bridge: [bridge],
    /// zenoh), supervised as the other services.
    #[arg(long)]
    pub bridge: bool,
}

impl RunArgs {
    /// The sensors of the run and how they are paced.
    pub fn system_source(&self) -> SystemSource {
        SystemSource {
            source: self.source,
            recording: self.recording.clone(),
            pace: !self.no_pace,
            seed: self.seed,
        }
    }
}

/// Runs `dimrad run`.
pub fn run(args: &RunArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let checked = check_settings(args.ipc.load()?, args.model.as_deref())?;
    let ipc_settings = checked.ipc(&args.ipc.overrides);
    let _deployment = claim_deployment(&ipc_settings)?;
    let shutdown = Shutdown::install()?;
    clean_up_after_crashes(&ipc_settings)?;
    let ipc = Ipc::open(&ipc_settings, &format!("dimrad-run-{}", std::process::id()))?;
    let events = open_after_cleanup(&ipc_settings, || StairEvents::with_node(&ipc))?;
    let StartedSystem {
        mut supervisor,
        readers_finish,
    } = start_system(
        &args.system_source(),
        &checked,
        &ipc_settings,
        &ipc,
        &RunTuning {
            bridge: args.bridge,
            ..RunTuning::default()
        },
    )?;
    let format = if args.json {
        EventFormat::Json
    } else {
        EventFormat::Table
    };
    let start = Instant::now();
    let mut readers_done_at: Option<Instant> = None;
    let mut poll_error = None;
    // Unpaced readers follow this display, so that it misses no event.
    let mut progress = ipc.publisher::<DisplayProgress>(Stage::EventPublish)?;
    let shown = show_events(&events, format, out, Some(&mut progress), |_| {
        if shutdown.is_requested() {
            return true;
        }
        if let Err(error) = supervisor.poll() {
            poll_error = Some(error);
            return true;
        }
        if readers_finish && readers_done_at.is_none() && supervisor.finite_children_done() {
            readers_done_at = Some(Instant::now());
        }
        args.duration_s
            .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
            || readers_done_at.is_some_and(|at| at.elapsed() >= Duration::from_millis(500))
    });
    let ended_streams = supervisor.ended_streams();
    supervisor.stop()?;
    let shown = shown?;
    if let Some(error) = poll_error {
        return Err(error);
    }
    let restarts: Vec<String> = supervisor
        .restarts()
        .into_iter()
        .filter(|(_, n)| *n > 0)
        .map(|(name, n)| format!("{name} ×{n}"))
        .collect();
    writeln!(
        err,
        "{shown} stair events, {} missed by this display; restarts: {}",
        events.events_lost(),
        if restarts.is_empty() {
            "none".to_string()
        } else {
            restarts.join(", ")
        }
    )?;
    if !ended_streams.is_empty() {
        bail!(
            "{} ended its stream on bad input (the error is in the log above)",
            ended_streams.join(", ")
        );
    }
    if shown == 0 {
        bail!(
            "no stair event reached this display: the DSP worker processed no frame \
             (see the log above)"
        );
    }
    Ok(())
}
