//! `dimrad record --out DIR [--depth-cm D --height-cm H]`: records the
//! running system's sensors and events as a recording directory
//! (docs/recording.md; the recorder is dimrad-recorder); `dimrad record
//! --label DIR --depth-cm D --height-cm H` sets the truth of a recording
//! afterwards.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context};
use dimrad_ipc::payload::{PointCloudFrame, RadarCubeFrame};
use dimrad_ipc::worker_state::WorkerStateRequest;
use dimrad_ipc::Ipc;
use dimrad_recorder::{Recorder, RecorderOptions, RecordingPlan};
use dimrad_recording::writer::label_recording;
use dimrad_recording::{RecordingMeta, TruthDimensions};
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};

use super::ipc_args::IpcArgs;
use dimrad_client::view::event_json;
use dimrad_settings::radar_cfg::read_radar_cfg;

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
    let radar = read_radar_cfg(&radar_cfg)?;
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
    let recorder = Recorder::open(&ipc)?;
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
    let plan = RecordingPlan {
        dir: dir.clone(),
        radar_cfg_text,
        meta,
        layout,
    };
    let options = RecorderOptions {
        queue_frames: args.queue_frames,
        // The worker answers before its next frame: give it the wait a
        // running system gets, and at least a few frame periods.
        state_timeout: wait.max(Duration::from_secs(2)),
        duration: args.duration_s.map(Duration::from_secs_f64),
        event_line: event_json,
    };
    tracing::info!(
        dir = %dir.display(),
        prefix = %settings.service_prefix,
        "recording; SIGINT/SIGTERM stops and closes the files"
    );
    let summary = recorder.record(&plan, &options, &|| shutdown.is_requested())?;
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
