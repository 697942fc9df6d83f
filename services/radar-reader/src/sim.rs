//! The `sim` source: the simulator as a live radar, approach after
//! approach, its raw cubes synthesized straight into the loaned
//! shared-memory sample and published when each frame becomes due on
//! CLOCK_MONOTONIC (the clock origin plus the frame's time).
//!
//! Like a real radar, which delivers a finished frame, the simulator
//! builds each frame ahead of its time (~1.6 ms of synthesis, started a
//! fifth of a period before the frame is due) and releases it when due:
//! the frame is complete (`Stage::AcquisitionComplete`) when the reader
//! holds all of it and its time has come, so the synthesis is not counted
//! as pipeline latency (docs/latency.md).

use dimrad_ipc::payload::{check_cube_capacity, CubeStreamStats, RadarCubeFrame, SourceKind};
use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns, Stage};
use dimrad_ipc::Ipc;
use dimrad_runtime::runtime::Pacer;
use dimrad_sim::live::LiveSimSettings;

use crate::common::{
    count_publish, should_stop, AllocationMeter, ReaderError, RunOptions, RunSummary,
};
use crate::frames::{fill_cube_frame, FrameMeta};
use crate::replay::linger;

/// How long before its due time a frame is built, as a fraction of the
/// time since the previous frame: 20 ms at 10 Hz, well beyond the
/// synthesis (~1.6 ms, p99 ~3.4 ms) and after the pipeline is done with
/// the previous frame.
const BUILD_LEAD: f64 = 0.2;

/// Runs the simulation until shutdown, the frame limit, or the end of a
/// non-looping simulation.
pub(crate) fn run(
    ipc: &Ipc,
    settings: &LiveSimSettings,
    linger_for: std::time::Duration,
    options: &RunOptions,
    summary: &mut RunSummary,
) -> Result<(), ReaderError> {
    let mut live = settings.open()?;
    // Only for a frame that no sample could be loaned for: it is still
    // synthesized (here), so that the stream stays the simulation's.
    let mut unpublished = live.simulation().new_cube();
    let layout = unpublished.layout();
    let capacity = check_cube_capacity(layout)?;
    let origin_ns = options.clock_origin_ns.unwrap_or_else(monotonic_ns);
    let pacer = Pacer::new(origin_ns, settings.pace).at_speed(settings.speed);
    let mut publisher = ipc.publisher::<RadarCubeFrame>(Stage::ReaderPublish)?;
    let mut meter = AllocationMeter::new(&publisher);
    let mut previous_due_s: Option<f64> = None;
    let mut resume = options.resume;
    tracing::info!(
        "simulating {} frames per approach ({layout}), seed {}, {} x {} cm stairs",
        live.simulation().frame_count(),
        settings.seed,
        settings.depth_cm,
        settings.height_cm
    );
    while !should_stop(options, summary) {
        meter.begin(summary.frames_published);
        let Some(due) = live.next_frame_due() else {
            break;
        };
        if let Some(point) = resume {
            // A restarted reader continues at the frame due now, after the
            // system's latest event: the frames before are synthesized
            // (the simulation's state follows every frame) but not sent.
            let past = settings.pace
                && sensor_time_ns(origin_ns, due.t_s / settings.speed) < monotonic_ns();
            if due.index <= point.after_frame || past {
                live.next_frame_into(unpublished.as_mut_slice());
                continue;
            }
            resume = None;
        }
        // Build the frame shortly before it is due, not right after the
        // previous one: the synthesis (a core for ~1.6 ms) would compete
        // with the pipeline's processing of the frame just published.
        let lead_s = previous_due_s.map_or(0.0, |previous| (due.t_s - previous) * BUILD_LEAD);
        previous_due_s = Some(due.t_s);
        if !pacer.wait_until(due.t_s - lead_s, &options.shutdown) {
            break;
        }
        let meta = FrameMeta {
            source: SourceKind::Sim,
            frame_index: due.index,
            t_ns: sensor_time_ns(origin_ns, due.t_s),
            // Stamped below, when the built frame is released.
            acquisition_complete_ns: 0,
        };
        let stats = CubeStreamStats {
            frames_complete: due.index + 1,
            ..CubeStreamStats::default()
        };
        let mut synthesized = false;
        // Whether the wait until due ended without a shutdown request.
        let mut running: Option<bool> = None;
        let result = publisher.publish(|out| {
            let samples = fill_cube_frame(out, capacity, &meta, stats);
            synthesized = live.next_frame_into(samples).is_some();
            out.missing_bytes = 0;
            out.complete = u32::from(synthesized);
            running = Some(pacer.wait_until(due.t_s, &options.shutdown));
            out.header
                .trace
                .stamp(Stage::AcquisitionComplete, monotonic_ns());
        });
        if !synthesized {
            live.next_frame_into(unpublished.as_mut_slice());
        }
        // No sample to loan: the frame is still paced (and lost).
        let running = running.unwrap_or_else(|| pacer.wait_until(due.t_s, &options.shutdown));
        count_publish(summary, result);
        meter.end(summary);
        if !running {
            break;
        }
    }
    linger(linger_for, options);
    Ok(())
}
