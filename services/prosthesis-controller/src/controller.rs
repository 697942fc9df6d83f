//! The controller's loop: waits for stair events in its own iceoryx2
//! WaitSet (as a controller with other inputs would), runs the
//! [`ModeSwitch`] and prints every decision on stdout (a line, or JSON).

use core::time::Duration;
use std::io::Write;
use std::time::Instant;

use alloc_counter::allocations_on_this_thread;
use dimrad_client::StairEvents;
use dimrad_runtime::startup::Started;
use iceoryx2::prelude::*;
use serde::Serialize;

use crate::{Decision, Mode, ModeSwitch, SwitchSettings};

/// Events received before the steady state begins (first receive).
const WARMUP_EVENTS: u64 = 2;

/// What the controller does with the events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerOptions {
    /// The mode switch's hysteresis.
    pub switch: SwitchSettings,
    /// Decisions as JSON lines (else one sentence each).
    pub json: bool,
    /// Stop after this many seconds (`None`: until shut down).
    pub duration_s: Option<f64>,
}

/// Counters of one run.
#[derive(Debug, Default, Serialize)]
pub struct Summary {
    /// Stair events received.
    pub events_received: u64,
    /// Events this controller missed (it read too slowly).
    pub events_lost: u64,
    /// Mode changes.
    pub decisions: u64,
    /// Heap allocations of the loop after [`WARMUP_EVENTS`], iceoryx2's
    /// WaitSet wake-ups excluded.
    pub steady_state_allocations: u64,
    /// Allocations inside iceoryx2's WaitSet wake-ups in the same span.
    pub iceoryx2_waitset_allocations: u64,
    /// The mode at exit.
    pub final_mode: Option<Mode>,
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

/// Runs the controller until shutdown (or `options.duration_s`) and
/// returns its counters.
pub fn run(options: &ControllerOptions, started: Started) -> anyhow::Result<Summary> {
    let Started { ipc, shutdown } = started;
    let node = format!("dimrad-prosthesis-controller-{}", std::process::id());
    let events = StairEvents::open(&ipc, &node)?;
    let mut switch = ModeSwitch::new(options.switch);
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("creating the WaitSet: {e}"))?;
    let _guard = waitset
        .attach_notification(events.wake_source())
        .map_err(|e| anyhow::anyhow!("attaching to the WaitSet: {e}"))?;
    // Creates stdout and its buffer now, not at the first decision.
    std::io::stdout().flush()?;
    let start = Instant::now();
    let mut summary = Summary::default();
    while !shutdown.is_requested()
        && options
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
            .map_err(|e| anyhow::anyhow!("waiting on the WaitSet: {e}"))?;
        let turn_start = allocations_on_this_thread();
        while let Some(event) = events.try_receive()? {
            summary.events_received += 1;
            if let Some(decision) = switch.update(&event) {
                summary.decisions += 1;
                print_decision(&decision, options.json)?;
            }
        }
        if steady {
            summary.iceoryx2_waitset_allocations += turn_start - before_wait;
            summary.steady_state_allocations += allocations_on_this_thread() - turn_start;
        }
    }
    summary.events_lost = events.events_lost();
    summary.final_mode = Some(switch.mode());
    Ok(summary)
}
