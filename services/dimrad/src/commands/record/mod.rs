//! `dimrad record --out DIR [--depth-cm D --height-cm H]`: a consumer of the
//! running system that writes what the sensors saw as a recording directory
//! (docs/recording.md); `dimrad record --label DIR --depth-cm D --height-cm
//! H` sets the truth of a recording afterwards.
//!
//! Two threads. The receiving thread (the per-frame path) waits on the raw
//! cubes, the IMU samples and the stair events, copies each into a buffer
//! reserved at start-up and hands it over a bounded queue; it never
//! formats, allocates or touches a file. The writer thread turns them into
//! `adc_data.bin`, `imu.csv` and `events.jsonl`
//! ([`dimrad_recording::writer::RecordingWriter`]). When the writer falls
//! behind, the receiving thread drops (and counts) what does not fit; the
//! system never waits for the recorder (iceoryx2's safe overflow).
//!
//! A recording starts at the frame whose DSP-worker state it holds
//! ([`start`]): begun at any moment of a run, it replays to the live events.

mod start;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use alloc_counter::allocations_on_this_thread;
use anyhow::{bail, Context};
use dimrad_client::StairEvents;
use dimrad_core::clock::seconds;
use dimrad_core::dca1000::RawCube;
use dimrad_core::imu::ImuSample as CoreImuSample;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{as_complex, ImuSample, PointCloudFrame, RadarCubeFrame};
use dimrad_ipc::worker_state::{WorkerStateRequest, WorkerStateSnapshot};
use dimrad_ipc::Ipc;
use dimrad_recording::writer::{label_recording, RecordingWriter, WrittenCounts};
use dimrad_recording::{RecordingMeta, TruthDimensions};
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};
use iceoryx2::prelude::{ipc, CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use serde::Serialize;

use super::common::read_radar_config;
use super::ipc_args::IpcArgs;
use dimrad_client::view::event_json;
use start::{RecordingStart, StateRequester};

/// File the recorder's counters go to when it stops.
pub const RECORDER_SUMMARY_FILE: &str = "recorder.json";

/// Arguments of `dimrad record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Where the running system is (and the [dsp_worker] section that gives
    /// the default radar configuration and mount).
    #[command(flatten)]
    pub ipc: IpcArgs,
    /// The recording directory to write (created; a directory that is not
    /// empty is refused unless --force is given).
    #[arg(long, required_unless_present = "label", conflicts_with = "label")]
    pub out: Option<PathBuf>,
    /// Empty a --out directory that is not empty, then record into it.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// How long to wait for a running system to publish raw cubes, s.
    #[arg(long, default_value_t = 10.0, value_parser = super::common::wait_seconds)]
    pub wait_s: f64,
    /// Set the truth of an existing recording instead of recording.
    #[arg(long, requires_all = ["depth_cm", "height_cm"])]
    pub label: Option<PathBuf>,
    /// The staircase's measured tread depth, cm (`[truth]` of meta.toml).
    #[arg(long, requires = "height_cm", value_parser = f64_in(1.0..=200.0))]
    pub depth_cm: Option<f64>,
    /// The staircase's measured riser height, cm.
    #[arg(long, requires = "depth_cm", value_parser = f64_in(1.0..=200.0))]
    pub height_cm: Option<f64>,
    /// The radar configuration in use (default: [dsp_worker] radar_cfg).
    #[arg(long)]
    pub radar_cfg: Option<PathBuf>,
    /// h_i, the radar's height with the tibia vertical, cm (default:
    /// [dsp_worker] mount_height_cm).
    #[arg(long, value_parser = f64_in(0.1..=500.0))]
    pub mount_height_cm: Option<f64>,
    /// τ, the boresight inclination, degrees (default: [dsp_worker]
    /// mount_tilt_deg).
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(-89.9..=89.9))]
    pub mount_tilt_deg: Option<f64>,
    /// Radar frames the writer may be behind before frames are dropped.
    #[arg(long, default_value_t = 64,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
    pub queue_frames: usize,
    /// Stop after this many seconds (default: at SIGINT/SIGTERM).
    #[arg(long, value_parser = f64_in(0.0..=MAX_DURATION_S))]
    pub duration_s: Option<f64>,
}

/// What the receiving thread hands to the writer.
// The items travel by value through a channel of fixed capacity: boxing the
// event to even out the variants would allocate once per frame.
#[allow(clippy::large_enum_variant)]
enum Item {
    /// A raw cube in one of the reserved buffers.
    Frame {
        /// The reader's frame index.
        index: u64,
        /// The samples.
        cube: RawCube,
    },
    /// An IMU sample.
    Imu {
        /// The reader's sample index.
        index: u64,
        /// Sensor-clock time, ns.
        t_ns: u64,
        /// Specific force, m/s², sensor frame.
        accel_mps2: [f32; 3],
        /// Angular rate, rad/s, sensor frame.
        gyro_radps: [f32; 3],
    },
    /// A stair event of the running system.
    Event(StairEvent),
    /// Where the recording starts: the worker's state at its frame 0.
    Start(RecordingStart),
}

/// The recorder's counters (`recorder.json`, and one JSON line on stdout).
#[derive(Debug, Default, Clone, Serialize)]
struct RecorderSummary {
    /// The live index of the recording's frame 0 (its worker state's).
    first_frame_index: Option<u64>,
    /// Requests for the worker's state sent until one could start the
    /// recording.
    state_requests: u64,
    /// Radar frames written with their data.
    frames_recorded: u64,
    /// Frames written zero-filled because the recorder never had them
    /// (lost in transport or dropped below); their times are kept.
    frames_zero_filled: u64,
    /// Frames the writer was too far behind for.
    frames_dropped_by_recorder: u64,
    /// Frames iceoryx2 overwrote before the recorder took them.
    frames_lost_in_transport: u64,
    /// Frames of another layout than radar.cfg's, not recorded.
    frames_of_another_layout: u64,
    /// IMU samples written to imu.csv.
    imu_samples_recorded: u64,
    /// Radar frames received before the recording's frame 0.
    frames_before_first_frame: u64,
    /// IMU samples the worker's chain had taken at frame 0, or taken
    /// before it (before t = 0).
    imu_samples_before_first_frame: u64,
    /// IMU samples the writer was too far behind for.
    imu_samples_dropped_by_recorder: u64,
    /// IMU samples lost in transport.
    imu_samples_lost_in_transport: u64,
    /// Event lines written to events.jsonl.
    events_recorded: u64,
    /// Events the writer was too far behind for.
    events_dropped_by_recorder: u64,
    /// Events lost in transport.
    events_lost_in_transport: u64,
    /// Heap allocations of the receiving thread between two waits, after
    /// [`WARMUP_FRAMES`] frames (the WaitSet's own, outside our code, are
    /// not counted: docs/running.md).
    steady_state_allocations: u64,
}

/// Frames received before the receiving thread's allocations are counted
/// (the first receives map shared memory).
const WARMUP_FRAMES: u64 = 2;

/// Runs `dimrad record`.
pub fn run(args: &RecordArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    if let Some(dir) = &args.label {
        let (Some(depth_cm), Some(height_cm)) = (args.depth_cm, args.height_cm) else {
            bail!("--label needs --depth-cm and --height-cm");
        };
        let meta = label_recording(
            dir,
            TruthDimensions {
                depth_cm,
                height_cm,
            },
        )?;
        writeln!(err, "{}: {}", dir.display(), meta.to_toml().trim())?;
        return Ok(());
    }
    let Some(dir) = &args.out else {
        bail!("dimrad record needs --out DIR (or --label DIR)");
    };
    let loaded = args.ipc.load()?;
    let worker = loaded.settings.dsp_worker.clone();
    let radar_cfg = args.radar_cfg.clone().unwrap_or(worker.radar_cfg);
    let radar = read_radar_config(&radar_cfg)?;
    let layout = radar
        .raw_frame_layout()
        .with_context(|| format!("{}: the recorder writes raw cubes", radar_cfg.display()))?;
    let radar_cfg_text = std::fs::read_to_string(&radar_cfg)
        .with_context(|| format!("reading {}", radar_cfg.display()))?;
    let meta_text = RecordingMeta {
        mount_height_cm: args
            .mount_height_cm
            .unwrap_or(f64::from(worker.mount_height_cm)),
        mount_tilt_deg: args
            .mount_tilt_deg
            .unwrap_or(f64::from(worker.mount_tilt_deg)),
        truth: args
            .depth_cm
            .zip(args.height_cm)
            .map(|(depth_cm, height_cm)| TruthDimensions {
                depth_cm,
                height_cm,
            }),
    }
    .to_toml();
    // Checked like a meta.toml read from disk.
    let meta = RecordingMeta::parse(&meta_text, "the recording's meta.toml")?;

    let replace = check_out_dir(dir, args.force)?;

    let settings = loaded.settings.ipc.resolve(&args.ipc.overrides);
    let shutdown = Shutdown::install()?;
    let ipc = Ipc::open(&settings, &format!("dimrad-record-{}", std::process::id()))?;
    let cubes = ipc.subscriber::<RadarCubeFrame>()?;
    let imu = ipc.subscriber::<ImuSample>()?;
    let events = StairEvents::with_node(&ipc)?;
    let snapshots = ipc.subscriber::<WorkerStateSnapshot>()?;
    let mut requester = StateRequester::new(&ipc)?;
    let wait = Duration::from_secs_f64(args.wait_s);
    let found = super::common::wait_for_publisher(&shutdown, wait, || {
        let points = ipc.connections::<PointCloudFrame>()?.publishers > 0;
        let cubes = ipc.connections::<RadarCubeFrame>()?.publishers > 0;
        let worker = ipc.connections::<WorkerStateRequest>()?.subscribers > 0;
        Ok((points || cubes) && worker)
    })?;
    if !found {
        bail!(
            "no running system publishes on {} with a DSP worker (waited {} s): start \
             `dimrad run` first, or check --ipc-prefix (here {:?})",
            ipc.service_name::<RadarCubeFrame>(),
            args.wait_s,
            settings.service_prefix
        );
    }
    if ipc.connections::<PointCloudFrame>()?.publishers > 0 {
        bail!(
            "the running system publishes point clouds ({}): dimrad record writes raw cubes only (docs/recording.md)",
            ipc.service_name::<PointCloudFrame>()
        );
    }
    if replace {
        empty_dir(dir)?;
    }
    let writer = RecordingWriter::create(dir, &radar_cfg_text, &meta, layout)?;

    // Every buffer the per-frame path uses is reserved here.
    let (free_tx, free_rx) = sync_channel::<RawCube>(args.queue_frames);
    for _ in 0..args.queue_frames {
        free_tx
            .try_send(RawCube::new(layout))
            .expect("the pool holds queue_frames cubes");
    }
    // Room for every reserved cube plus 2 s of IMU (200 Hz) and events.
    let (items_tx, items_rx) = sync_channel::<Item>(args.queue_frames + 400 + 20);
    let writing = spawn_writer(writer, items_rx, free_tx.clone(), args.queue_frames)?;
    tracing::info!(
        dir = %dir.display(),
        prefix = %settings.service_prefix,
        "recording; SIGINT/SIGTERM stops and closes the files"
    );

    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|error| anyhow::anyhow!("creating the WaitSet: {error:?}"))?;
    let attach = |listener| {
        waitset
            .attach_notification(listener)
            .map_err(|error| anyhow::anyhow!("attaching to the WaitSet: {error:?}"))
    };
    let _cube_guard = attach(cubes.wake_source())?;
    let _imu_guard = attach(imu.wake_source())?;
    let _event_guard = attach(events.wake_source())?;
    let _snapshot_guard = attach(snapshots.wake_source())?;
    requester.request()?;
    // The worker answers before its next frame: give it the wait a running
    // system gets, and at least a few frame periods.
    let state_timeout = wait.max(Duration::from_secs(2));

    let mut summary = RecorderSummary::default();
    let start = Instant::now();
    let mut writer_gone = false;
    let mut frames_received = 0u64;
    let mut no_state = false;
    while !shutdown.is_requested()
        && !writer_gone
        && !args
            .duration_s
            .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
    {
        if requester.timed_out(state_timeout) {
            no_state = true;
            break;
        }
        waitset
            .wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(100),
            )
            .map_err(|error| anyhow::anyhow!("waiting: {error:?}"))?;
        let turn_start = allocations_on_this_thread();
        let counted = frames_received >= WARMUP_FRAMES;
        cubes.clear_wakeups()?;
        imu.clear_wakeups()?;
        while let Some(frame) = cubes.receive()? {
            frames_received += 1;
            requester.frame_received(frame.header.frame_index);
            if frame.layout() != Some(layout) {
                summary.frames_of_another_layout += 1;
                continue;
            }
            let Ok(mut cube) = free_rx.try_recv() else {
                summary.frames_dropped_by_recorder += 1;
                continue;
            };
            cube.as_mut_slice()
                .copy_from_slice(as_complex(frame.samples()));
            let item = Item::Frame {
                index: frame.header.frame_index,
                cube,
            };
            match items_tx.try_send(item) {
                Ok(()) => {}
                Err(TrySendError::Full(Item::Frame { cube, .. })) => {
                    summary.frames_dropped_by_recorder += 1;
                    let _ = free_tx.try_send(cube);
                }
                Err(_) => writer_gone = true,
            }
        }
        while let Some(sample) = imu.receive()? {
            requester.imu_received(sample.header.frame_index);
            let item = Item::Imu {
                index: sample.header.frame_index,
                t_ns: sample.header.t_ns,
                accel_mps2: sample.accel_mps2,
                gyro_radps: sample.gyro_radps,
            };
            match items_tx.try_send(item) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => summary.imu_samples_dropped_by_recorder += 1,
                Err(TrySendError::Disconnected(_)) => writer_gone = true,
            }
        }
        while let Some(event) = events.try_receive()? {
            match items_tx.try_send(Item::Event(event)) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => summary.events_dropped_by_recorder += 1,
                Err(TrySendError::Disconnected(_)) => writer_gone = true,
            }
        }
        while let Some(snapshot) = snapshots.receive()? {
            if let Some(start) = requester.consider(&snapshot)? {
                // Once per recording, and never lost: the writer takes it
                // at once.
                if items_tx.send(Item::Start(start)).is_err() {
                    writer_gone = true;
                }
            }
        }
        if counted {
            summary.steady_state_allocations += allocations_on_this_thread() - turn_start;
        }
    }
    drop(items_tx);
    let written = writing
        .join()
        .map_err(|_| anyhow::anyhow!("the writer thread panicked"))??;
    summary.state_requests = requester.requests_sent;
    if no_state {
        bail!(
            "the DSP worker sent no state the recording could start from within {} s \
             ({} requests on {}): is the worker running and processing frames?",
            state_timeout.as_secs_f64(),
            requester.requests_sent,
            ipc.service_name::<WorkerStateRequest>()
        );
    }
    summary.first_frame_index = written.first_frame_index;
    summary.frames_before_first_frame = written.frames_before_first_frame;
    summary.frames_recorded = written.counts.frames;
    summary.frames_zero_filled = written.counts.filler_frames;
    summary.frames_lost_in_transport = cubes.frames_lost();
    summary.imu_samples_recorded = written.counts.imu_samples;
    summary.imu_samples_before_first_frame = written.imu_before_first_frame;
    summary.imu_samples_lost_in_transport = imu.frames_lost();
    summary.events_recorded = written.counts.event_lines;
    summary.events_lost_in_transport = events.events_lost();
    let json = serde_json::to_string(&summary)?;
    let summary_path = dir.join(RECORDER_SUMMARY_FILE);
    std::fs::write(&summary_path, format!("{json}\n"))
        .with_context(|| format!("writing {}", summary_path.display()))?;
    writeln!(out, "{json}")?;
    if summary.frames_recorded == 0 {
        tracing::warn!(
            "no radar frame was recorded: the system stopped, or its frames were of another \
             layout than {} ({} of them)",
            radar_cfg.display(),
            summary.frames_of_another_layout
        );
    }
    writeln!(
        err,
        "{}: {} frames ({} zero-filled), {} IMU samples, {} events",
        dir.display(),
        summary.frames_recorded + summary.frames_zero_filled,
        summary.frames_zero_filled,
        summary.imu_samples_recorded,
        summary.events_recorded
    )?;
    Ok(())
}

/// Checks that `dir` may be recorded into: it does not exist, is empty, or
/// `force` is given; true when its contents are to be replaced.
fn check_out_dir(dir: &Path, force: bool) -> anyhow::Result<bool> {
    let mut entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(error) => bail!("--out {}: {error}", dir.display()),
    };
    if entries.next().is_none() {
        return Ok(false);
    }
    if !force {
        bail!(
            "--out {}: the directory is not empty (a recording, or other files): choose \
             another directory, or give --force to replace its contents",
            dir.display()
        );
    }
    Ok(true)
}

/// Removes everything in `dir` (--force), keeping the directory.
fn empty_dir(dir: &Path) -> anyhow::Result<()> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        let removed = if path.is_dir() && !path.is_symlink() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.with_context(|| format!("--force: removing {}", path.display()))?;
    }
    Ok(())
}

/// What the writer thread wrote.
struct Written {
    counts: WrittenCounts,
    first_frame_index: Option<u64>,
    frames_before_first_frame: u64,
    imu_before_first_frame: u64,
}

/// Radar frames the writer thread holds while the recording's start is
/// not known yet; older ones go back to the pool (they would precede it).
fn frames_held_before_start(queue_frames: usize) -> usize {
    (queue_frames / 2).max(1)
}

/// The writer thread: holds what arrives until the recording's start is
/// known, then writes every item from it on in order, returns the cubes to
/// the pool, and closes the files once the receiving thread hangs up.
fn spawn_writer(
    mut writer: RecordingWriter,
    items: Receiver<Item>,
    free: SyncSender<RawCube>,
    queue_frames: usize,
) -> anyhow::Result<JoinHandle<anyhow::Result<Written>>> {
    let thread = std::thread::Builder::new()
        .name("recording-writer".into())
        .spawn(move || {
            let mut written = Written {
                counts: WrittenCounts::default(),
                first_frame_index: None,
                frames_before_first_frame: 0,
                imu_before_first_frame: 0,
            };
            let mut start: Option<RecordingStart> = None;
            let mut held: std::collections::VecDeque<Item> = std::collections::VecDeque::new();
            let mut held_frames = 0;
            for item in items {
                if let Item::Start(known) = item {
                    known.file.write(writer.dir())?;
                    writer.start_at(known.first_frame_index);
                    written.first_frame_index = Some(known.first_frame_index);
                    for item in held.drain(..) {
                        write_item(&mut writer, &known, item, &free, &mut written)?;
                    }
                    start = Some(known);
                    continue;
                }
                match &start {
                    Some(known) => write_item(&mut writer, known, item, &free, &mut written)?,
                    None => {
                        if matches!(item, Item::Frame { .. }) {
                            held_frames += 1;
                        }
                        held.push_back(item);
                        if held_frames > frames_held_before_start(queue_frames) {
                            let oldest = held
                                .iter()
                                .position(|item| matches!(item, Item::Frame { .. }));
                            if let Some(Item::Frame { cube, .. }) =
                                oldest.and_then(|at| held.remove(at))
                            {
                                let _ = free.try_send(cube);
                                held_frames -= 1;
                                written.frames_before_first_frame += 1;
                            }
                        }
                    }
                }
            }
            written.counts = writer.finish()?;
            Ok(written)
        })?;
    Ok(thread)
}

/// Writes one item of a recording that starts at `start` (or counts why
/// it is not part of it).
fn write_item(
    writer: &mut RecordingWriter,
    start: &RecordingStart,
    item: Item,
    free: &SyncSender<RawCube>,
    written: &mut Written,
) -> anyhow::Result<()> {
    match item {
        Item::Frame { index, cube, .. } => {
            if start.keeps_frame(index) {
                writer.write_frame(index, &cube)?;
            } else {
                written.frames_before_first_frame += 1;
            }
            let _ = free.try_send(cube);
        }
        Item::Imu {
            index,
            t_ns,
            accel_mps2,
            gyro_radps,
        } => {
            if start.keeps_imu(index, t_ns) {
                writer.write_imu(&CoreImuSample {
                    t_s: seconds(t_ns - start.first_frame_t_ns),
                    accel_mps2,
                    gyro_radps,
                })?;
            } else {
                written.imu_before_first_frame += 1;
            }
        }
        Item::Event(event) => {
            if start.keeps_frame(event.header.frame_index) {
                writer.write_event_line(&event_json(&event))?;
            }
        }
        Item::Start(_) => {}
    }
    Ok(())
}
