//! `dimrad bench latency`: the pipeline runs (each wait strategy on each
//! transport at the real rate, then the flat-out ramp), the 1 kHz reference
//! streams after them, and the report.

use std::io::Write;
use std::time::Duration;

use anyhow::Context;
use dimrad::system::IpcArgs;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{ImuSample, RadarCubeFrame};
use dimrad_ipc::Transport;
use dimrad_runtime::realtime::RealtimeService;
use dimrad_runtime::runtime::Shutdown;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::radar_cfg::read_radar_cfg;
use dimrad_sim::live::LiveSimSettings;
use dimrad_supervisor::RunTuning;

use crate::args::{LatencyArgs, ModeArg};
use crate::bridge_hop::RemoteProbe;
use crate::hop::HopSchedule;
use crate::peer::PeerLauncher;
use crate::pipeline::{measure_pipeline, PacedSpec};
use crate::plot;
use crate::receiving_end::on_receiving_thread;
use crate::reference::{iceoryx2_hop, unix_socket_hop, ReceiverWait};
use crate::report::{BenchReport, ModeReport, ReferenceReport};
use crate::stress::CpuLoad;

/// Interval of the reference streams: 1 kHz
/// (a 10 Hz stream of 10,000 frames would take 17 minutes per stream).
const REFERENCE_INTERVAL: Duration = Duration::from_millis(1);
/// Speeds of the flat-out ramp.
const FLAT_OUT_SPEEDS: [f64; 6] = [4.0, 8.0, 16.0, 32.0, 64.0, 128.0];

/// One pipeline run of the bench.
#[derive(Clone)]
struct Step {
    /// The mode's name in the table and the JSON.
    name: String,
    strategy: dsp_worker::WaitStrategy,
    transport: Transport,
    /// Pacing speed of the simulated sensors (None: the real rate).
    speed: Option<f64>,
    frames: u64,
    /// With the bridge and a remote subscriber (`--bridge`).
    bridge: bool,
}

/// The real-rate runs: each wait strategy on each transport, in the order
/// given. A strategy given again (to interleave the runs against the VM's
/// drift) gets its repetition in the name; the shared-memory runs keep
/// the names of a bench without the copying transport.
fn real_rate_steps(
    strategies: &[dsp_worker::WaitStrategy],
    transports: &[Transport],
    frames: u64,
) -> Vec<Step> {
    let mut steps = Vec::new();
    for (index, &strategy) in strategies.iter().enumerate() {
        let repeat = strategies[..index]
            .iter()
            .filter(|&&s| s == strategy)
            .count();
        let base = match (strategies.len(), repeat) {
            (1, _) => "real_rate".to_owned(),
            (_, 0) => format!("real_rate_{}", strategy.name()),
            (_, repeat) => format!("real_rate_{}_{}", strategy.name(), repeat + 1),
        };
        for &transport in transports {
            let name = match transport {
                Transport::SharedMemory => base.clone(),
                Transport::UnixSocket => format!("{base}_unix_socket"),
            };
            steps.push(Step {
                name,
                strategy,
                transport,
                speed: None,
                frames,
                bridge: false,
            });
        }
    }
    steps
}

/// With `--bridge`: the first run again, with the bridge and a remote
/// subscriber, right after it (side by side in the table).
fn with_bridge_step(mut steps: Vec<Step>) -> Vec<Step> {
    if let Some(first) = steps.first() {
        let bridged = Step {
            name: format!("{}_bridge", first.name),
            bridge: true,
            ..first.clone()
        };
        steps.insert(1, bridged);
    }
    steps
}

/// The stress load for `what` when `--stress` asks for it (dropping it
/// stops it).
fn stress_load(stress: bool, what: &str) -> anyhow::Result<Option<CpuLoad>> {
    if !stress {
        return Ok(None);
    }
    let load = CpuLoad::start().context("cannot start the stress load")?;
    tracing::info!(threads = load.threads(), "stress load on for {what}");
    Ok(Some(load))
}

/// The five 1 kHz reference streams of `frames` frames each, one after the
/// other, each sent by a peer of `peers` and received on a thread with the
/// set-up of the pipeline's receiver of that stream (the worker the cube
/// and IMU frames, the consumer the events); the cube receivers wait as
/// `worker_wait` says.
fn measure_references(
    peers: &PeerLauncher,
    frames: u64,
    worker_wait: ReceiverWait,
    cube_bytes: usize,
) -> anyhow::Result<ReferenceReport> {
    let schedule = || HopSchedule::when_ready(frames, REFERENCE_INTERVAL);
    let config = peers.document();
    let (worker, consumer) = (
        RealtimeService::DspWorker,
        RealtimeService::ProsthesisController,
    );
    Ok(ReferenceReport::new(
        schedule(),
        on_receiving_thread(worker, "reference-cube", config, || {
            iceoryx2_hop::<RadarCubeFrame>(peers, schedule(), worker_wait)
        })?,
        on_receiving_thread(worker, "reference-socket-cube", config, || {
            unix_socket_hop(peers, cube_bytes, schedule())
        })?,
        on_receiving_thread(worker, "reference-imu", config, || {
            iceoryx2_hop::<ImuSample>(peers, schedule(), worker_wait)
        })?,
        on_receiving_thread(consumer, "reference-event", config, || {
            iceoryx2_hop::<StairEvent>(peers, schedule(), ReceiverWait::Event)
        })?,
        on_receiving_thread(consumer, "reference-socket-event", config, || {
            unix_socket_hop(peers, size_of::<StairEvent>(), schedule())
        })?,
        cube_bytes,
    ))
}

/// The simulated radar's frame period and the bytes of one of its cube
/// frames as a copying transport would carry them (header, dimensions,
/// counters and the used samples).
fn sim_frame(sim: &LiveSimSettings) -> anyhow::Result<(Duration, usize, usize)> {
    let config = read_radar_cfg(&sim.radar_cfg)?;
    let samples = config.raw_frame_layout()?.complex_samples_per_frame();
    let bytes = RadarCubeFrame::wire_bytes(samples);
    let period = Duration::from_secs_f64(config.derived().frame_period_s);
    Ok((period, samples, bytes))
}

/// Runs `dimrad bench latency`: every pipeline run, the 1 kHz references,
/// the table on `out`, the JSON and the plot where `args` say.
pub fn run(args: &LatencyArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let shutdown = Shutdown::install()?;
    let loaded = args.ipc.load()?;
    let (frame_period, cube_samples, cube_bytes) = sim_frame(&loaded.settings.sim)?;
    let base_prefix = format!("bench-{}", std::process::id());
    let real_rate = args.mode != ModeArg::FlatOut;
    let flat_out = args.mode != ModeArg::RealRate;
    let configured = loaded.settings.dsp_worker.clone();
    let strategies = if args.wait_strategy.is_empty() {
        vec![configured.wait_strategy]
    } else {
        args.wait_strategy.clone()
    };
    let worker_with = |strategy| dsp_worker::DspWorkerSettings {
        wait_strategy: strategy,
        ..configured.clone()
    };
    let mut paced_settings = loaded.settings.ipc.resolve(&args.ipc.overrides);
    paced_settings.service_prefix = format!("{base_prefix}-paced");
    let paced_spec = |strategy| PacedSpec {
        peers: PeerLauncher::new(paced_settings.clone(), cube_samples, &loaded),
        period: frame_period,
        worker_wait: ReceiverWait::of_worker(&worker_with(strategy)),
    };
    let load = |what: &str| stress_load(args.stress, what);
    let transports = if args.transport.is_empty() {
        vec![Transport::SharedMemory, Transport::UnixSocket]
    } else {
        args.transport.clone()
    };
    let mut steps = if real_rate {
        real_rate_steps(&strategies, &transports, args.frames)
    } else {
        Vec::new()
    };
    if args.bridge {
        steps = with_bridge_step(steps);
    }
    let mut bridge_hop = None;
    let mut mode_reports = Vec::new();
    let mut run_step = |step: &Step| -> anyhow::Result<ModeReport> {
        let Step {
            name,
            strategy,
            transport,
            speed,
            frames,
            bridge,
        } = step;
        let ipc_args = IpcArgs {
            overrides: IpcOverrides {
                ipc_prefix: Some(format!("{base_prefix}-{name}")),
                ipc_transport: Some(*transport),
                ..args.ipc.overrides.clone()
            },
            ..args.ipc.clone()
        };
        writeln!(
            err,
            "bench: pipeline, {name}, {frames} frames, wait strategy {}, transport {}",
            strategy.name(),
            transport.name()
        )?;
        let _load = load(name)?;
        let tuning = RunTuning {
            radar_frames: *frames,
            worker_args: vec!["--wait-strategy".into(), strategy.name().into()],
            sim_speed: *speed,
            bridge: *bridge,
        };
        // The raw iceoryx2 hops paced like the pipeline run alongside the
        // real rate on shared memory (target (a) compares the two).
        let paced = (speed.is_none() && *transport == Transport::SharedMemory)
            .then(|| paced_spec(*strategy));
        let remote = if *bridge {
            let dir = dimrad_supervisor::binaries::own_dir()?;
            Some(RemoteProbe::start(
                &dir,
                loaded.path(),
                &args.bridge_endpoint,
            )?)
        } else {
            None
        };
        // The bench is the pipeline's consumer: the controller's set-up.
        let measured = on_receiving_thread(
            RealtimeService::ProsthesisController,
            "consumer",
            &loaded.settings,
            || {
                measure_pipeline(
                    &ipc_args,
                    &tuning,
                    paced.as_ref(),
                    !args.no_stall_probe,
                    &shutdown,
                )
            },
        )?;
        if let Some(remote) = remote {
            bridge_hop = Some(remote.finish()?);
        }
        Ok(ModeReport::new(
            name,
            *strategy,
            *transport,
            speed.unwrap_or(1.0),
            &measured,
            cube_bytes,
        ))
    };
    for step in &steps {
        mode_reports.push(run_step(step)?);
    }
    if flat_out {
        let frames = (args.frames / 5).max(50);
        for speed in FLAT_OUT_SPEEDS {
            let report = run_step(&Step {
                name: format!("flat_out_{speed}x"),
                strategy: strategies[0],
                transport: transports[0],
                speed: Some(speed),
                frames,
                bridge: false,
            })?;
            let lost = report.frames_lost > 0;
            mode_reports.push(report);
            if lost || shutdown.is_requested() {
                break;
            }
        }
    }
    let mut reference_settings = loaded.settings.ipc.resolve(&args.ipc.overrides);
    reference_settings.service_prefix = format!("{base_prefix}-reference");
    writeln!(
        err,
        "bench: reference hops, {} frames each at 1 kHz",
        args.frames
    )?;
    let reference = {
        let _load = load("the reference hops")?;
        let peers = PeerLauncher::new(reference_settings.clone(), cube_samples, &loaded);
        let worker_wait = ReceiverWait::of_worker(&worker_with(strategies[0]));
        measure_references(&peers, args.frames, worker_wait, cube_bytes)?
    };
    dimrad_ipc::housekeeping::remove_dead_nodes(&reference_settings)?;
    dimrad_ipc::housekeeping::remove_dead_nodes(&paced_settings)?;
    let report = BenchReport::new(args, frame_period, mode_reports, reference);
    report.write_table(out)?;
    if let Some(hop) = &bridge_hop {
        writeln!(
            out,
            "\nbridge hop (event publish → remote subscriber over zenoh, another process): \
             {} events, p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            hop.events, hop.p50_us, hop.p99_us, hop.max_us
        )?;
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        plot::plot_latency(path, &report)?;
    }
    Ok(())
}
