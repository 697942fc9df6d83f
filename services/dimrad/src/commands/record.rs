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
use dimrad_ipc::Ipc;
use dimrad_recording::writer::{label_recording, RecordingWriter, WrittenCounts};
use dimrad_recording::{RecordingMeta, TruthDimensions};
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};
use iceoryx2::prelude::{ipc, CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use serde::Serialize;

use super::common::read_radar_config;
use super::event_view::event_json;
use super::ipc_args::IpcArgs;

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
        /// Acquisition time on the sensor clock, ns.
        t_ns: u64,
        /// The samples.
        cube: RawCube,
    },
    /// An IMU sample.
    Imu {
        /// Sensor-clock time, ns.
        t_ns: u64,
        /// Specific force, m/s², sensor frame.
        accel_mps2: [f32; 3],
        /// Angular rate, rad/s, sensor frame.
        gyro_radps: [f32; 3],
    },
    /// A stair event of the running system.
    Event(StairEvent),
}

/// The recorder's counters (`recorder.json`, and one JSON line on stdout).
#[derive(Debug, Default, Clone, Serialize)]
struct RecorderSummary {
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
    /// IMU samples taken before the first recorded frame (before t = 0).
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
    let found =
        super::common::wait_for_publisher(&shutdown, Duration::from_secs_f64(args.wait_s), || {
            let points = ipc.connections::<PointCloudFrame>()?.publishers > 0;
            let cubes = ipc.connections::<RadarCubeFrame>()?.publishers > 0;
            Ok(points || cubes)
        })?;
    if !found {
        bail!(
            "no running system publishes on {} (waited {} s): start `dimrad run` first, or \
             check --ipc-prefix (here {:?})",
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
    let writing = spawn_writer(writer, items_rx, free_tx.clone())?;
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

    let mut summary = RecorderSummary::default();
    let start = Instant::now();
    let mut writer_gone = false;
    let mut frames_received = 0u64;
    while !shutdown.is_requested()
        && !writer_gone
        && !args
            .duration_s
            .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
    {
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
                t_ns: frame.header.t_ns,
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
            let item = Item::Imu {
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
        if counted {
            summary.steady_state_allocations += allocations_on_this_thread() - turn_start;
        }
    }
    drop(items_tx);
    let written = writing
        .join()
        .map_err(|_| anyhow::anyhow!("the writer thread panicked"))??;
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
    imu_before_first_frame: u64,
}

/// The writer thread: writes every item in order, returns the cubes to the
/// pool, and closes the files once the receiving thread hangs up.
fn spawn_writer(
    mut writer: RecordingWriter,
    items: Receiver<Item>,
    free: SyncSender<RawCube>,
) -> anyhow::Result<JoinHandle<anyhow::Result<Written>>> {
    let thread = std::thread::Builder::new()
        .name("recording-writer".into())
        .spawn(move || {
            // t = 0 of the recording: the first recorded frame's time. IMU
            // samples that come before it wait here (off the per-frame path).
            let mut origin_ns: Option<u64> = None;
            let mut early: Vec<(u64, [f32; 3], [f32; 3])> = Vec::new();
            let mut imu_before_first_frame = 0;
            let mut write_imu = |writer: &mut RecordingWriter,
                                 origin_ns: u64,
                                 (t_ns, accel_mps2, gyro_radps): (u64, [f32; 3], [f32; 3])|
             -> anyhow::Result<()> {
                if t_ns < origin_ns {
                    imu_before_first_frame += 1;
                    return Ok(());
                }
                writer.write_imu(&CoreImuSample {
                    t_s: seconds(t_ns - origin_ns),
                    accel_mps2,
                    gyro_radps,
                })?;
                Ok(())
            };
            for item in items {
                match item {
                    Item::Frame { index, t_ns, cube } => {
                        writer.write_frame(index, &cube)?;
                        let _ = free.try_send(cube);
                        if origin_ns.is_none() {
                            origin_ns = Some(t_ns);
                            for sample in early.drain(..) {
                                write_imu(&mut writer, t_ns, sample)?;
                            }
                        }
                    }
                    Item::Imu {
                        t_ns,
                        accel_mps2,
                        gyro_radps,
                    } => match origin_ns {
                        Some(origin_ns) => {
                            write_imu(&mut writer, origin_ns, (t_ns, accel_mps2, gyro_radps))?
                        }
                        None => early.push((t_ns, accel_mps2, gyro_radps)),
                    },
                    Item::Event(event) => writer.write_event_line(&event_json(&event))?,
                }
            }
            let counts = writer.finish()?;
            Ok(Written {
                counts,
                imu_before_first_frame: imu_before_first_frame + early.len() as u64,
            })
        })?;
    Ok(thread)
}
