//! `dimrad-prosthesis-controller`: waits for stair events in its own
//! iceoryx2 WaitSet (as a controller with other inputs would), runs the
//! walking/stair-ascent [`ModeSwitch`] and prints every decision (a line,
//! or JSON with `--json`); on exit it prints its counters as one JSON line
//! on stderr.

use core::time::Duration;
use std::process::ExitCode;
use std::time::Instant;

use std::io::Write;

use alloc_counter::{allocations_on_this_thread, CountingAllocator};
use anyhow::Context;
use clap::Parser;
use dimrad_client::StairEvents;
use dimrad_runtime::realtime::{set_up, RealtimeService};
use dimrad_runtime::runtime::Shutdown;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{f32_in, f64_in, ConfigArg, MAX_DURATION_S};
use iceoryx2::prelude::*;
use prosthesis_controller::{Decision, Mode, ModeSwitch, SwitchSettings};
use serde::Serialize;

// Counts allocations so that the controller can prove its steady state
// allocates nothing (Summary::steady_state_allocations).
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Events received before the steady state begins (first receive).
const WARMUP_EVENTS: u64 = 2;

/// Counters of one run, printed as one JSON line on stderr at exit.
#[derive(Debug, Default, Serialize)]
struct Summary {
    /// Stair events received.
    events_received: u64,
    /// Events this controller missed (it read too slowly).
    events_lost: u64,
    /// Mode changes.
    decisions: u64,
    /// Heap allocations of the loop after [`WARMUP_EVENTS`], iceoryx2's
    /// WaitSet wake-ups excluded.
    steady_state_allocations: u64,
    /// Allocations inside iceoryx2's WaitSet wake-ups in the same span.
    iceoryx2_waitset_allocations: u64,
    /// The mode at exit.
    final_mode: Option<Mode>,
}

/// An example prosthesis controller.
#[derive(Debug, Parser)]
#[command(name = "dimrad-prosthesis-controller", version)]
struct Args {
    /// The settings file (the controller uses `[ipc]`, `[realtime]` and
    /// `[prosthesis_controller.realtime]`).
    #[command(flatten)]
    config: ConfigArg,
    /// Overrides of the running system's `[ipc]` settings.
    #[command(flatten)]
    ipc: IpcOverrides,
    /// Consecutive stair frames to enter stair ascent.
    #[arg(long, default_value_t = SwitchSettings::default().enter_frames,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    enter_frames: u32,
    /// Largest distance to the first riser that counts, m.
    #[arg(long, default_value_t = SwitchSettings::default().enter_distance_m,
          value_parser = f32_in(0.0..=100.0))]
    enter_distance_m: f32,
    /// Largest σ of that distance that counts, m.
    #[arg(long, default_value_t = SwitchSettings::default().max_distance_sigma_m)]
    max_distance_sigma_m: f32,
    /// Largest σ of the tracked step height that counts, cm.
    #[arg(long, default_value_t = SwitchSettings::default().max_height_sigma_cm)]
    max_height_sigma_cm: f32,
    /// Consecutive frames without stairs to return to walking.
    #[arg(long, default_value_t = SwitchSettings::default().exit_frames,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    exit_frames: u32,
    /// Decisions as JSON lines.
    #[arg(long)]
    json: bool,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = f64_in(0.0..=MAX_DURATION_S))]
    duration_s: Option<f64>,
}

/// Prints one decision, formatting straight into stdout's buffer
/// (allocation-free once that buffer exists).
fn print_decision(decision: &Decision, json: bool) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    if json {
        serde_json::to_writer(&mut out, decision)?;
        writeln!(out)?;
        return Ok(());
    }
    let name = |mode| match mode {
        Mode::Walking => "walking",
        Mode::StairAscent => "stair ascent",
    };
    write!(
        out,
        "frame {}: {} → {}",
        decision.frame,
        name(decision.from),
        name(decision.to)
    )?;
    match (decision.riser_m, decision.step_cm) {
        (Some(riser), Some((d, h))) => {
            write!(out, " (riser {riser:.2} m, step {d:.1} × {h:.1} cm)")?
        }
        (Some(riser), None) => write!(out, " (riser {riser:.2} m)")?,
        _ => {}
    }
    writeln!(out)?;
    Ok(())
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let loaded = args.config.load()?;
    let settings = loaded.settings.ipc.resolve(&args.ipc);
    let realtime = loaded
        .settings
        .realtime_settings(RealtimeService::ProsthesisController)?;
    set_up(RealtimeService::ProsthesisController, &realtime);
    let shutdown = Shutdown::install()?;
    let node = format!("dimrad-prosthesis-controller-{}", std::process::id());
    let events = StairEvents::open(&settings, &node)?;
    let mut switch = ModeSwitch::new(SwitchSettings {
        enter_frames: args.enter_frames,
        enter_distance_m: args.enter_distance_m,
        max_distance_sigma_m: args.max_distance_sigma_m,
        max_height_sigma_cm: args.max_height_sigma_cm,
        exit_frames: args.exit_frames,
    });
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
    let _guard = waitset
        .attach_notification(events.wake_source())
        .map_err(|e| anyhow::anyhow!("WaitSet attach: {e:?}"))?;
    // Creates stdout and its buffer now, not at the first decision.
    std::io::stdout().flush()?;
    let start = Instant::now();
    let mut summary = Summary::default();
    while !shutdown.is_requested()
        && args
            .duration_s
            .is_none_or(|s| start.elapsed().as_secs_f64() < s)
    {
        let steady = summary.events_received >= WARMUP_EVENTS;
        let before_wait = allocations_on_this_thread();
        waitset
            .wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(100),
            )
            .map_err(|e| anyhow::anyhow!("WaitSet wait: {e:?}"))?;
        let turn_start = allocations_on_this_thread();
        while let Some(event) = events.try_receive()? {
            summary.events_received += 1;
            if let Some(decision) = switch.update(&event) {
                summary.decisions += 1;
                print_decision(&decision, args.json)?;
            }
        }
        if steady {
            summary.iceoryx2_waitset_allocations += turn_start - before_wait;
            summary.steady_state_allocations += allocations_on_this_thread() - turn_start;
        }
    }
    summary.events_lost = events.events_lost();
    summary.final_mode = Some(switch.mode());
    eprintln!("{}", serde_json::to_string(&summary)?);
    Ok(())
}

fn main() -> ExitCode {
    dimrad_runtime::runtime::run_service(|| real_main().context("prosthesis controller stopped"))
}
