//! The bench's results: the table on stdout, the JSON file, the targets of
//! latency targets (docs/latency.md) with whether each is met.

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

use serde::Serialize;

use crate::args::LatencyArgs;
use crate::hop::HopSchedule;
use crate::pipeline::{MissCounts, PipelineMeasurement, END_TO_END_INDEX, QUANTITIES};
use crate::reference::{HopMeasurement, PacedHops};
use crate::stall_probe::MachineStallReport;
use crate::stats::{InMicroseconds, LatencyStatsUs};
use dimrad_ipc::Transport;

/// Points of each plotted distribution.
const CDF_POINTS: usize = 1000;
/// Target (a): end to end at most this many times the raw hops it uses.
const PIPELINE_OVER_RAW_LIMIT: f64 = 1.5;

/// A latency distribution kept for the plot (not written to JSON).
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// (latency µs, cumulative fraction).
    pub cdf_us: Vec<(f64, f64)>,
}

/// A transport as its name in settings and on the command line.
fn transport_name<S: serde::Serializer>(transport: &Transport, out: S) -> Result<S::Ok, S::Error> {
    out.serialize_str(transport.name())
}

/// One mode's results.
#[derive(Debug, Clone, Serialize)]
pub struct ModeReport {
    /// `real_rate`, or `flat_out_{speed}x` for a flat-out step.
    pub mode: String,
    /// The DSP worker's wait strategy.
    pub wait_strategy: &'static str,
    /// How the frames travelled (`shared-memory` or `unix-socket` in JSON).
    #[serde(serialize_with = "transport_name")]
    pub transport: Transport,
    /// Pacing speed of the simulated sensors (1: real rate).
    pub speed: f64,
    /// Frames the radar reader sent.
    pub frames_requested: u64,
    /// Events this consumer received.
    pub events_received: u64,
    /// Frames that never became an event here.
    pub frames_lost: u64,
    /// Of those, events this consumer missed itself.
    pub events_lost_by_consumer: u64,
    /// Reader sequence number of the first lost frame.
    pub first_lost_frame: Option<u64>,
    /// Frames per second over the run.
    pub frame_rate_hz: f64,
    /// Frames per second before the first lost frame (the sustained rate).
    pub rate_before_first_loss_hz: f64,
    /// The deadline monitor's misses, by kind.
    pub deadline_misses: MissCounts,
    /// Per stage and end to end.
    pub latency: BTreeMap<&'static str, LatencyStatsUs>,
    /// Transport + publish + delivery of each frame: what the pipeline's
    /// IPC adds around its computation (the cube hop, the event hop).
    pub ipc_latency: LatencyStatsUs,
    /// The DSP worker's CPU use during the run, % of one core.
    pub worker_cpu_percent: Option<f64>,
    /// The raw iceoryx2 hops the pipeline uses, measured during this run
    /// at its frame period (real rate only).
    pub paced_reference: Option<PacedReport>,
    /// The machine's stalls during this run, and the deadline misses they
    /// explain (None: `--no-stall-probe`).
    pub machine_stalls: Option<MachineStallReport>,
    #[serde(skip)]
    curves: Vec<Curve>,
}

/// The raw hops paced like the pipeline, measured during its run.
#[derive(Debug, Clone, Serialize)]
pub struct PacedReport {
    /// Radar cube frame, received with the worker's wait.
    pub iceoryx2_cube: HopReport,
    /// IMU sample, received with the worker's wait.
    pub iceoryx2_imu: HopReport,
    /// Stair event, received with an event wait (as the consumer).
    pub iceoryx2_event: HopReport,
    /// Sum of the three (p50 + p50, p99 + p99, ...).
    pub sum_of_hops: LatencyStatsUs,
}

impl PacedReport {
    fn new(measured: &PacedHops, cube_bytes: usize) -> Self {
        let cube = HopReport::new("paced iceoryx2 cube hop", cube_bytes, &measured.cube);
        let imu = HopReport::new(
            "paced iceoryx2 IMU hop",
            size_of::<dimrad_ipc::payload::ImuSample>(),
            &measured.imu,
        );
        let event = HopReport::new(
            "paced iceoryx2 event hop",
            size_of::<dimrad_ipc::events::StairEvent>(),
            &measured.event,
        );
        let sum_of_hops = sum(&sum(&cube.latency, &imu.latency), &event.latency);
        Self {
            iceoryx2_cube: cube,
            iceoryx2_imu: imu,
            iceoryx2_event: event,
            sum_of_hops,
        }
    }

    /// The three streams with their table names.
    pub fn streams(&self) -> [(&'static str, &HopReport); 3] {
        [
            ("paced iceoryx2 cube", &self.iceoryx2_cube),
            ("paced iceoryx2 imu", &self.iceoryx2_imu),
            ("paced iceoryx2 event", &self.iceoryx2_event),
        ]
    }
}

impl ModeReport {
    /// The report of one pipeline run in mode `mode` (`cube_bytes`: the
    /// cube frame's used bytes).
    pub fn new(
        mode: &str,
        wait_strategy: dsp_worker::WaitStrategy,
        transport: Transport,
        speed: f64,
        measured: &PipelineMeasurement,
        cube_bytes: usize,
    ) -> Self {
        let latency = QUANTITIES
            .iter()
            .zip(&measured.latency)
            .map(|((name, _, _), histogram)| (*name, histogram.stats_us()))
            .collect();
        let paced_reference = measured
            .paced
            .as_ref()
            .map(|paced| PacedReport::new(paced, cube_bytes));
        let mut curves = vec![
            Curve {
                label: format!("{mode}: end to end"),
                cdf_us: measured.latency[END_TO_END_INDEX].cdf_us(CDF_POINTS),
            },
            Curve {
                label: format!("{mode}: cube hop (transport)"),
                cdf_us: measured.latency[1].cdf_us(CDF_POINTS),
            },
            Curve {
                label: format!("{mode}: event hop (delivery)"),
                cdf_us: measured.latency[4].cdf_us(CDF_POINTS),
            },
        ];
        if let Some(paced) = &paced_reference {
            curves.extend(paced.streams().map(|(_, hop)| hop.curve.clone()));
        }
        Self {
            mode: mode.to_owned(),
            wait_strategy: wait_strategy.name(),
            transport,
            speed,
            frames_requested: measured.frames_requested,
            events_received: measured.events_received,
            frames_lost: measured.frames_lost(),
            events_lost_by_consumer: measured.events_lost_by_consumer,
            first_lost_frame: measured.first_lost_frame,
            frame_rate_hz: measured.frame_rate_hz(),
            rate_before_first_loss_hz: measured.rate_before_first_loss_hz(),
            deadline_misses: measured.misses,
            latency,
            ipc_latency: measured.ipc_latency.stats_us(),
            worker_cpu_percent: measured.worker_cpu_percent,
            paced_reference,
            machine_stalls: measured
                .machine
                .as_ref()
                .map(|machine| machine.report(&measured.miss_spans)),
            curves,
        }
    }

    /// The distributions to plot: end to end and the two hops.
    pub fn curves(&self) -> &[Curve] {
        &self.curves
    }
}

/// One reference stream's results.
#[derive(Debug, Clone, Serialize)]
pub struct HopReport {
    /// Bytes per frame.
    pub frame_bytes: usize,
    /// Publisher stamp → receive.
    pub latency: LatencyStatsUs,
    /// Frames that never arrived.
    pub frames_lost: u64,
    /// The process that sent the stream (the bench received it).
    pub sender_pid: u32,
    #[serde(skip)]
    curve: Curve,
}

impl HopReport {
    fn new(label: &str, frame_bytes: usize, measured: &HopMeasurement) -> Self {
        Self {
            frame_bytes,
            latency: measured.latency.stats_us(),
            frames_lost: measured.frames_lost,
            sender_pid: measured.sender_pid,
            curve: Curve {
                label: label.into(),
                cdf_us: measured.latency.cdf_us(CDF_POINTS),
            },
        }
    }

    /// The distribution to plot.
    pub fn curve(&self) -> &Curve {
        &self.curve
    }
}

/// The reference hops: iceoryx2 alone and a Unix socket, both payloads.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceReport {
    /// Frames per stream.
    pub frames: u64,
    /// Interval between frames, µs.
    pub interval_us: f64,
    /// iceoryx2, a radar cube frame.
    pub iceoryx2_cube: HopReport,
    /// Unix socket, the same bytes as the cube frame.
    pub unix_socket_cube: HopReport,
    /// iceoryx2, an IMU sample.
    pub iceoryx2_imu: HopReport,
    /// iceoryx2, a stair event.
    pub iceoryx2_event: HopReport,
    /// Unix socket, the stair event's bytes.
    pub unix_socket_event: HopReport,
}

impl ReferenceReport {
    /// Collects the five streams (`cube_bytes`: the cube frame's used bytes).
    pub fn new(
        schedule: HopSchedule,
        iceoryx2_cube: HopMeasurement,
        unix_socket_cube: HopMeasurement,
        iceoryx2_imu: HopMeasurement,
        iceoryx2_event: HopMeasurement,
        unix_socket_event: HopMeasurement,
        cube_bytes: usize,
    ) -> Self {
        let event_bytes = size_of::<dimrad_ipc::events::StairEvent>();
        Self {
            frames: schedule.frames,
            interval_us: schedule.interval.as_secs_f64() * 1e6,
            iceoryx2_cube: HopReport::new("iceoryx2 cube hop", cube_bytes, &iceoryx2_cube),
            unix_socket_cube: HopReport::new("Unix socket cube hop", cube_bytes, &unix_socket_cube),
            iceoryx2_imu: HopReport::new(
                "iceoryx2 IMU hop",
                size_of::<dimrad_ipc::payload::ImuSample>(),
                &iceoryx2_imu,
            ),
            iceoryx2_event: HopReport::new("iceoryx2 event hop", event_bytes, &iceoryx2_event),
            unix_socket_event: HopReport::new(
                "Unix socket event hop",
                event_bytes,
                &unix_socket_event,
            ),
        }
    }

    /// The five streams with their table names.
    pub fn streams(&self) -> [(&'static str, &HopReport); 5] {
        [
            ("iceoryx2 cube", &self.iceoryx2_cube),
            ("unix socket cube", &self.unix_socket_cube),
            ("iceoryx2 imu", &self.iceoryx2_imu),
            ("iceoryx2 event", &self.iceoryx2_event),
            ("unix socket event", &self.unix_socket_event),
        ]
    }
}

/// Ratios of two latencies at p50 and p99.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ratio {
    /// At the median.
    pub p50: f64,
    /// At the 99th percentile.
    pub p99: f64,
}

impl Ratio {
    fn of(numerator: &LatencyStatsUs, denominator: &LatencyStatsUs) -> Self {
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
        Self {
            p50: ratio(numerator.p50_us, denominator.p50_us),
            p99: ratio(numerator.p99_us, denominator.p99_us),
        }
    }
}

/// A latency target and whether this run met it.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    /// What is required.
    pub target: String,
    /// What was measured.
    pub measured: String,
    /// Whether it holds (None: reported only, no limit).
    pub met: Option<bool>,
}

/// Per mode: the pipeline against the raw hops it uses.
#[derive(Debug, Clone, Serialize)]
pub struct ModeRatios {
    /// Which raw hops: `paced` (the same rate, during the run) or `1 kHz`.
    pub baseline: &'static str,
    /// Sum of the raw cube, IMU and event hops.
    pub raw_hops: LatencyStatsUs,
    /// End to end over `raw_hops` (target (a)).
    pub end_to_end_over_raw_hops: Ratio,
    /// The pipeline's IPC part over the raw cube + event hops.
    pub ipc_over_raw_cube_and_event: Ratio,
}

/// A run on the copying transport against the shared-memory run of the
/// same wait strategy in the same bench.
#[derive(Debug, Clone, Serialize)]
pub struct CopyingOverZeroCopy {
    /// The shared-memory run.
    pub shared_memory: String,
    /// End to end, Unix sockets over shared memory.
    pub end_to_end: Ratio,
    /// The pipeline's IPC part (transport + publish + delivery).
    pub ipc: Ratio,
    /// The DSP worker's CPU use, Unix sockets over shared memory.
    pub worker_cpu: Option<f64>,
}

/// Everything the bench measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Logical CPUs of this machine.
    pub cpus: usize,
    /// Radar frames per mode.
    pub frames: u64,
    /// Whether every core was loaded.
    pub stress: bool,
    /// The worker's wait strategies, in the order run.
    pub wait_strategies: Vec<&'static str>,
    /// The simulated radar's frame period, ms.
    pub frame_period_ms: f64,
    /// The pipeline runs.
    pub modes: Vec<ModeReport>,
    /// The reference hops at 1 kHz.
    pub reference: ReferenceReport,
    /// Unix socket over iceoryx2, cube frame.
    pub unix_socket_over_iceoryx2_cube: Ratio,
    /// Unix socket over iceoryx2, stair event.
    pub unix_socket_over_iceoryx2_event: Ratio,
    /// Per shared-memory mode: the pipeline against the raw hops it uses
    /// (the paced ones for the real rate, the 1 kHz ones flat out).
    pub pipeline_over_raw_hops: BTreeMap<String, ModeRatios>,
    /// Per Unix-socket mode: the same pipeline on the copying transport
    /// against its shared-memory run.
    pub copying_over_zero_copy: BTreeMap<String, CopyingOverZeroCopy>,
    /// The latency targets.
    pub targets: Vec<Target>,
}

fn sum(a: &LatencyStatsUs, b: &LatencyStatsUs) -> LatencyStatsUs {
    LatencyStatsUs {
        count: a.count.min(b.count),
        p50_us: a.p50_us + b.p50_us,
        p99_us: a.p99_us + b.p99_us,
        p999_us: a.p999_us + b.p999_us,
        max_us: a.max_us + b.max_us,
    }
}

fn mode_ratios(mode: &ModeReport, reference: &ReferenceReport) -> ModeRatios {
    let (baseline, cube, imu, event) = match &mode.paced_reference {
        Some(paced) => (
            "paced",
            &paced.iceoryx2_cube.latency,
            &paced.iceoryx2_imu.latency,
            &paced.iceoryx2_event.latency,
        ),
        None => (
            "1 kHz",
            &reference.iceoryx2_cube.latency,
            &reference.iceoryx2_imu.latency,
            &reference.iceoryx2_event.latency,
        ),
    };
    let raw_hops = sum(&sum(cube, imu), event);
    ModeRatios {
        baseline,
        raw_hops,
        end_to_end_over_raw_hops: Ratio::of(&mode.latency["end_to_end"], &raw_hops),
        ipc_over_raw_cube_and_event: Ratio::of(&mode.ipc_latency, &sum(cube, event)),
    }
}

impl BenchReport {
    /// Assembles the report and checks the targets.
    pub fn new(
        args: &LatencyArgs,
        frame_period: Duration,
        modes: Vec<ModeReport>,
        reference: ReferenceReport,
    ) -> Self {
        let pipeline_over_raw_hops: BTreeMap<String, ModeRatios> = modes
            .iter()
            .filter(|mode| mode.transport == Transport::SharedMemory)
            .map(|mode| (mode.mode.clone(), mode_ratios(mode, &reference)))
            .collect();
        let copying_over_zero_copy = copying_over_zero_copy(&modes);
        let targets = targets(&modes, &pipeline_over_raw_hops, args.stress);
        Self {
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            frames: args.frames,
            stress: args.stress,
            wait_strategies: {
                let mut names: Vec<&'static str> = Vec::new();
                for mode in &modes {
                    if !names.contains(&mode.wait_strategy) {
                        names.push(mode.wait_strategy);
                    }
                }
                names
            },
            frame_period_ms: frame_period.as_secs_f64() * 1e3,
            unix_socket_over_iceoryx2_cube: Ratio::of(
                &reference.unix_socket_cube.latency,
                &reference.iceoryx2_cube.latency,
            ),
            unix_socket_over_iceoryx2_event: Ratio::of(
                &reference.unix_socket_event.latency,
                &reference.iceoryx2_event.latency,
            ),
            pipeline_over_raw_hops,
            copying_over_zero_copy,
            modes,
            reference,
            targets,
        }
    }

    /// The human-readable table.
    pub fn write_table(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let row = |out: &mut dyn Write, name: &str, stats: &LatencyStatsUs| {
            writeln!(
                out,
                "  {name:<22} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
                stats.count, stats.p50_us, stats.p99_us, stats.p999_us, stats.max_us
            )
        };
        let heading = |out: &mut dyn Write, title: &str| {
            writeln!(out, "{title}")?;
            writeln!(
                out,
                "  {:<22} {:>8} {:>10} {:>10} {:>10} {:>10}",
                "µs", "count", "p50", "p99", "p99.9", "max"
            )
        };
        writeln!(
            out,
            "dimrad bench latency: {} frames, {} CPUs, stress {}, wait strategies {}",
            self.frames,
            self.cpus,
            if self.stress { "on" } else { "off" },
            self.wait_strategies.join(", ")
        )?;
        for mode in &self.modes {
            heading(
                out,
                &format!(
                    "\n{} ({}, {}): {} events of {} frames, {} lost ({} by this consumer), {:.1} frames/s \
                     ({:.1} before the first loss); deadline misses: {} over budget, {} gaps, {} \
                     silences",
                    mode.mode,
                    mode.wait_strategy,
                    mode.transport.name(),
                    mode.events_received,
                    mode.frames_requested,
                    mode.frames_lost,
                    mode.events_lost_by_consumer,
                    mode.frame_rate_hz,
                    mode.rate_before_first_loss_hz,
                    mode.deadline_misses.over_budget,
                    mode.deadline_misses.sequence_gap,
                    mode.deadline_misses.silent_producer
                ),
            )?;
            for (name, _, _) in QUANTITIES {
                row(out, name, &mode.latency[name])?;
            }
            row(out, "ipc (transp+pub+deliv)", &mode.ipc_latency)?;
            if let Some(paced) = &mode.paced_reference {
                for (name, hop) in paced.streams() {
                    row(out, name, &hop.latency)?;
                }
                row(out, "paced raw hops, sum", &paced.sum_of_hops)?;
            }
            if let Some(cpu) = mode.worker_cpu_percent {
                writeln!(out, "  DSP worker CPU: {cpu:.1} % of one core")?;
            }
            if let Some(machine) = &mode.machine_stalls {
                let lateness = &machine.wakeup_lateness;
                writeln!(
                    out,
                    "  machine: probe wake-up lateness p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; {} \
                     stalls ≥ 0.5 ms ({} ≥ 5 ms, longest {:.1} ms); steal {}; deadline misses \
                     explained by stalls: {} of {}",
                    lateness.p50_us,
                    lateness.p99_us,
                    lateness.max_us,
                    machine.stalls,
                    machine.stalls_over_5_ms,
                    machine.longest_stall_ms,
                    machine
                        .steal_ms
                        .map_or_else(|| "not readable".to_owned(), |ms| format!("{ms:.0} ms")),
                    machine.misses_explained_by_stalls,
                    machine.misses_measured
                )?;
                writeln!(out, "  stall probe: {}", machine.probe)?;
            }
        }
        heading(
            out,
            &format!(
                "\nreference hops: {} frames each, one every {:.0} µs",
                self.reference.frames, self.reference.interval_us
            ),
        )?;
        for (name, hop) in self.reference.streams() {
            row(out, &format!("{name} {} B", hop.frame_bytes), &hop.latency)?;
        }
        writeln!(
            out,
            "\nunix socket / iceoryx2: cube p50 {:.2}×, p99 {:.2}×; event p50 {:.2}×, p99 {:.2}×",
            self.unix_socket_over_iceoryx2_cube.p50,
            self.unix_socket_over_iceoryx2_cube.p99,
            self.unix_socket_over_iceoryx2_event.p50,
            self.unix_socket_over_iceoryx2_event.p99
        )?;
        for (mode, ratios) in &self.pipeline_over_raw_hops {
            writeln!(
                out,
                "{mode}: against the {} raw hops: end to end p50 {:.2}×, p99 {:.2}×; ipc / \
                 (cube + event) p50 {:.2}×, p99 {:.2}×",
                ratios.baseline,
                ratios.end_to_end_over_raw_hops.p50,
                ratios.end_to_end_over_raw_hops.p99,
                ratios.ipc_over_raw_cube_and_event.p50,
                ratios.ipc_over_raw_cube_and_event.p99
            )?;
        }
        for (mode, ratios) in &self.copying_over_zero_copy {
            write!(
                out,
                "{mode} / {}: end to end p50 {:.2}×, p99 {:.2}×; ipc p50 {:.2}×, p99 {:.2}×",
                ratios.shared_memory,
                ratios.end_to_end.p50,
                ratios.end_to_end.p99,
                ratios.ipc.p50,
                ratios.ipc.p99
            )?;
            match ratios.worker_cpu {
                Some(cpu) => writeln!(out, "; DSP worker CPU {cpu:.2}×")?,
                None => writeln!(out)?,
            }
        }
        writeln!(out, "\ntargets:")?;
        for target in &self.targets {
            let verdict = match target.met {
                Some(true) => "met",
                Some(false) => "NOT met",
                None => "reported",
            };
            writeln!(out, "  [{verdict}] {}: {}", target.target, target.measured)?;
        }
        Ok(())
    }
}

/// Each Unix-socket mode against the shared-memory mode of the same wait
/// strategy: the one just before it in the bench's order.
fn copying_over_zero_copy(modes: &[ModeReport]) -> BTreeMap<String, CopyingOverZeroCopy> {
    let mut ratios = BTreeMap::new();
    for (index, mode) in modes.iter().enumerate() {
        if mode.transport != Transport::UnixSocket {
            continue;
        }
        let Some(zero_copy) = modes[..index].iter().rev().find(|other| {
            other.transport == Transport::SharedMemory
                && other.wait_strategy == mode.wait_strategy
                && other.speed == mode.speed
        }) else {
            continue;
        };
        let worker_cpu = match (mode.worker_cpu_percent, zero_copy.worker_cpu_percent) {
            (Some(copying), Some(shared)) if shared > 0.0 => Some(copying / shared),
            _ => None,
        };
        ratios.insert(
            mode.mode.clone(),
            CopyingOverZeroCopy {
                shared_memory: zero_copy.mode.clone(),
                end_to_end: Ratio::of(
                    &mode.latency["end_to_end"],
                    &zero_copy.latency["end_to_end"],
                ),
                ipc: Ratio::of(&mode.ipc_latency, &zero_copy.ipc_latency),
                worker_cpu,
            },
        );
    }
    ratios
}

fn targets(
    modes: &[ModeReport],
    ratios: &BTreeMap<String, ModeRatios>,
    stress: bool,
) -> Vec<Target> {
    let mut targets = Vec::new();
    for mode in modes {
        let e2e = &mode.latency["end_to_end"];
        let Some(ratio) = ratios.get(&mode.mode) else {
            // A run on the copying transport: compared with its
            // shared-memory run, not held to the targets.
            continue;
        };
        let raw = &ratio.raw_hops;
        targets.push(Target {
            target: format!(
                "(a) {}: end to end p50, p99 ≤ {PIPELINE_OVER_RAW_LIMIT} × the {} raw hops (cube + \
                 imu + event)",
                mode.mode, ratio.baseline
            ),
            measured: format!(
                "end to end {:.1} / {:.1} µs against {:.1} / {:.1} µs ({:.2}× / {:.2}×)",
                e2e.p50_us,
                e2e.p99_us,
                PIPELINE_OVER_RAW_LIMIT * raw.p50_us,
                PIPELINE_OVER_RAW_LIMIT * raw.p99_us,
                ratio.end_to_end_over_raw_hops.p50,
                ratio.end_to_end_over_raw_hops.p99
            ),
            met: Some(
                raw.count > 0
                    && e2e.p50_us <= PIPELINE_OVER_RAW_LIMIT * raw.p50_us
                    && e2e.p99_us <= PIPELINE_OVER_RAW_LIMIT * raw.p99_us,
            ),
        });
        if mode.speed <= 1.0 {
            targets.push(Target {
                target: format!(
                    "(b) {}{}: no frame lost",
                    mode.mode,
                    if stress { ", stress" } else { "" }
                ),
                measured: format!("{} lost", mode.frames_lost),
                met: Some(mode.frames_lost == 0),
            });
            let misses = mode.deadline_misses;
            targets.push(Target {
                target: format!(
                    "(b) {}{}: no deadline miss",
                    mode.mode,
                    if stress {
                        ", stress (counted only)"
                    } else {
                        ""
                    }
                ),
                measured: format!(
                    "{} over budget, {} gaps, {} silences{}",
                    misses.over_budget,
                    misses.sequence_gap,
                    misses.silent_producer,
                    mode.machine_stalls
                        .as_ref()
                        .map_or(String::new(), |machine| format!(
                        " ({} of the {} over budget or silent explained by the machine's stalls)",
                        machine.misses_explained_by_stalls, machine.misses_measured
                    ))
                ),
                met: (!stress).then_some(misses == MissCounts::default()),
            });
        }
    }
    let flat_out: Vec<&ModeReport> = modes.iter().filter(|mode| mode.speed > 1.0).collect();
    if !flat_out.is_empty() {
        // The simulator saturates before the pipeline: the fastest pace
        // is not always the highest achieved rate.
        let sustained = flat_out
            .iter()
            .filter(|mode| mode.frames_lost == 0)
            .max_by(|a, b| a.frame_rate_hz.total_cmp(&b.frame_rate_hz));
        let first_lossy = flat_out.iter().find(|mode| mode.frames_lost > 0);
        targets.push(Target {
            target: "(c) flat out: sustained frame rate before the first loss".into(),
            measured: format!(
                "{}; {}",
                sustained.map_or("lost frames at every speed".to_string(), |mode| format!(
                    "{:.1} frames/s without loss at {}x",
                    mode.frame_rate_hz, mode.speed
                )),
                first_lossy.map_or("no loss at any speed tried".to_string(), |mode| format!(
                    "first loss at {}x ({:.1} frames/s offered, frame {})",
                    mode.speed,
                    mode.frame_rate_hz,
                    mode.first_lost_frame.unwrap_or_default()
                ))
            ),
            met: None,
        });
    }
    targets
}
