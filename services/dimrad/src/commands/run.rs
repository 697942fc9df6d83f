//! `dimrad run [--source sim|uart|dca1000|replay] [--recording DIR]
//! [--no-pace] [--json]`: starts the whole system — radar reader, IMU
//! reader, DSP worker, deadline monitor — supervises it, and shows the
//! stair events live until SIGINT/SIGTERM (or the end of a replay).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::bail;
use dimrad_client::StairEvents;
use dimrad_ipc::flow::DisplayProgress;
use dimrad_ipc::housekeeping::remove_dead_nodes;
use dimrad_ipc::instance::InstanceLock;
use dimrad_ipc::payload::{ImuSample, Payload, PointCloudFrame, RadarCubeFrame};
use dimrad_ipc::runtime::Shutdown;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::{Ipc, IpcSettings};
use dimrad_recording::Recording;
use dimrad_settings::cli::{f64_in, MAX_DURATION_S};
use dimrad_settings::LoadedSettings;
use dimrad_sim::live::LiveSimSettings;

use super::ipc_args::IpcArgs;
use super::monitor::{show_events, EventFormat};
use crate::supervisor::binaries::{ensure_binaries, own_dir, SERVICE_BINARIES};
use crate::supervisor::{ChildSpec, OnSuccess, Supervisor};

/// Where the sensor data comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceArg {
    /// Simulated sensors, no hardware: both readers' `sim` sources ([sim]).
    Sim,
    /// The IWR1642's UART (point clouds) and the WT901 IMU.
    Uart,
    /// The DCA1000's raw ADC stream and the WT901 IMU.
    Dca1000,
    /// A recording directory (--recording), paced at its frame times.
    Replay,
}

/// Arguments of `dimrad run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Settings and where the services meet.
    #[command(flatten)]
    pub ipc: IpcArgs,
    /// The sensor source.
    #[arg(long, value_enum, default_value = "sim")]
    pub source: SourceArg,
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
}

/// The whole settings document, parsed and range-checked before anything
/// starts (a bad key anywhere stops `dimrad run` with its name and line),
/// and the worker's section with the command line applied.
pub struct CheckedSettings {
    /// The settings document and its file.
    pub loaded: LoadedSettings,
    worker: dsp_worker::DspWorkerSettings,
}

impl CheckedSettings {
    /// The IPC settings of the run: the command line over `[ipc]`.
    pub fn ipc(&self, args: &IpcArgs) -> IpcSettings {
        self.loaded.settings.ipc.resolve(&args.overrides)
    }
}

/// Reads the settings document, applies the command line to the worker's
/// section and loads its model.
pub fn check_settings(args: &RunArgs) -> anyhow::Result<CheckedSettings> {
    let loaded = args.ipc.load()?;
    let mut worker = loaded.settings.dsp_worker.clone();
    if let Some(model) = &args.model {
        worker.model = PathBuf::from(model);
    }
    dsp_worker::load_network(&worker)?;
    Ok(CheckedSettings { loaded, worker })
}

/// How the processes of one run are started.
struct Plan {
    radar_input: dsp_worker::RadarInput,
    radar_args: Vec<String>,
    imu_args: Vec<String>,
    worker_args: Vec<String>,
    /// Replays and simulations end (live sensors do not).
    readers_finish: bool,
    /// Both readers and the worker get one clock origin: the chain then
    /// sees the recording's (simulation's) own times, as `dimrad replay`.
    shared_clock: bool,
}

/// How far in the future the shared clock origin lies when the worker
/// starts: time for it and the readers to come up before the first frame.
const STARTUP_MARGIN: Duration = Duration::from_millis(1500);

fn arg(value: impl AsRef<std::ffi::OsStr>) -> String {
    value.as_ref().to_string_lossy().into_owned()
}

fn replay_plan(dir: &Path, pace: bool) -> anyhow::Result<Plan> {
    let recording = Recording::open(dir)?;
    let Some(imu_csv) = &recording.imu_csv else {
        bail!("{}: no imu.csv: the worker needs the IMU", dir.display());
    };
    let radar_input = if recording.adc_data.is_some() {
        dsp_worker::RadarInput::Cube
    } else {
        dsp_worker::RadarInput::Points
    };
    let mut radar_args = vec![
        "--source".into(),
        "replay".into(),
        "--recording".into(),
        arg(dir),
    ];
    let mut imu_args = vec![
        "--source".into(),
        "csv".into(),
        "--csv".into(),
        arg(imu_csv),
    ];
    if !pace {
        radar_args.push("--no-pace".into());
        imu_args.push("--no-pace".into());
    }
    let worker_args = vec![
        "--radar-cfg".into(),
        arg(recording.radar_cfg_path()),
        "--mount-height-cm".into(),
        recording.meta.mount_height_cm.to_string(),
        "--mount-tilt-deg".into(),
        recording.meta.mount_tilt_deg.to_string(),
    ];
    Ok(Plan {
        radar_input,
        radar_args,
        imu_args,
        worker_args,
        readers_finish: true,
        shared_clock: true,
    })
}

/// The simulated sensors of `[sim]`: both readers' `sim` sources.
fn sim_plan(sim: &LiveSimSettings, seed: Option<u64>, pace: bool) -> anyhow::Result<Plan> {
    let mut sim = sim.clone();
    if let Some(seed) = seed {
        sim.seed = seed;
    }
    // Built once here to check [sim] and to learn the simulated mount.
    let simulation = sim.open()?;
    let walker = &simulation.simulation().params().walker;
    let mut reader_args = vec!["--source".into(), "sim".into()];
    if let Some(seed) = seed {
        reader_args.extend(["--sim-seed".into(), seed.to_string()]);
    }
    if !pace {
        reader_args.push("--no-pace".into());
    }
    Ok(Plan {
        radar_input: dsp_worker::RadarInput::Cube,
        radar_args: reader_args.clone(),
        imu_args: reader_args,
        worker_args: vec![
            "--radar-cfg".into(),
            arg(&sim.radar_cfg),
            "--mount-height-cm".into(),
            (walker.mount_height_m * 100.0).to_string(),
            "--mount-tilt-deg".into(),
            walker.mount_tilt_deg.to_string(),
        ],
        readers_finish: !sim.loop_approaches,
        shared_clock: true,
    })
}

fn live_plan(radar_source: &str, radar_input: dsp_worker::RadarInput) -> Plan {
    Plan {
        radar_input,
        radar_args: vec!["--source".into(), radar_source.into()],
        imu_args: vec!["--source".into(), "serial".into()],
        worker_args: Vec::new(),
        readers_finish: false,
        shared_clock: false,
    }
}

/// The options every process of the run gets: the settings file (none
/// when the settings are the built-in ones, which every process then
/// takes too) and the IPC settings.
fn common_args(settings: &LoadedSettings, ipc: &IpcSettings) -> Vec<String> {
    let config = settings
        .path()
        .map(|path| ["--config".into(), arg(path)])
        .into_iter()
        .flatten();
    config
        .chain([
            "--iceoryx2-config".into(),
            arg(&ipc.iceoryx2_config),
            "--ipc-prefix".into(),
            ipc.service_prefix.clone(),
            "--ipc-transport".into(),
            ipc.transport.name().into(),
        ])
        .collect()
}

fn spec(dir: &Path, name: &'static str, args: Vec<String>, on_success: OnSuccess) -> ChildSpec {
    ChildSpec {
        name,
        exe: dir.join(name),
        args,
        on_success,
        resumes: false,
    }
}

/// Waits until `ready` holds, polling the supervisor meanwhile; `what`
/// names the awaited state in the error.
fn wait_until(
    supervisor: &mut Supervisor,
    what: &str,
    mut ready: impl FnMut() -> anyhow::Result<bool>,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(20);
    while !ready()? {
        supervisor.poll()?;
        if Instant::now() >= deadline {
            bail!("{what} did not happen within 20 s (see the log above)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// What a caller other than `dimrad run` (the latency bench) changes in
/// the processes it starts.
#[derive(Debug, Clone, Default)]
pub struct RunTuning {
    /// The radar reader stops after this many frames (0: never).
    pub radar_frames: u64,
    /// Further options of the DSP worker.
    pub worker_args: Vec<String>,
    /// Pacing speed of the simulated sensors (None: `[sim] speed`).
    pub sim_speed: Option<f64>,
}

/// The started system: its supervisor, and whether its readers finish.
pub struct StartedSystem {
    /// Watches the four processes.
    pub supervisor: Supervisor,
    /// The readers end by themselves (replay, non-looping simulation).
    pub readers_finish: bool,
}

/// Starts the four processes in order (monitor, worker, then the readers
/// once the worker listens) with the settings `checked` from `args`.
/// Subscribe to the outputs through `ipc` before calling it, so that no
/// event is missed.
pub fn start_system(
    args: &RunArgs,
    checked: &CheckedSettings,
    ipc: &Ipc,
    tuning: &RunTuning,
) -> anyhow::Result<StartedSystem> {
    let ipc_settings = checked.ipc(&args.ipc);
    let dir = own_dir()?;
    ensure_binaries(&dir, &SERVICE_BINARIES)?;
    let mut plan = match args.source {
        SourceArg::Replay => {
            let Some(recording) = &args.recording else {
                bail!("--source replay needs --recording DIR");
            };
            replay_plan(recording, !args.no_pace)?
        }
        SourceArg::Sim => sim_plan(&checked.loaded.settings.sim, args.seed, !args.no_pace)?,
        SourceArg::Uart => live_plan("uart", dsp_worker::RadarInput::Points),
        SourceArg::Dca1000 => live_plan("dca1000", dsp_worker::RadarInput::Cube),
    };
    let common = common_args(&checked.loaded, &ipc_settings);
    let with_common = |mut extra: Vec<String>| {
        let mut all = common.clone();
        all.append(&mut extra);
        all
    };
    let mut supervisor = Supervisor::new(ipc_settings.clone());
    supervisor.follow_events(ipc)?;
    supervisor.start(spec(
        &dir,
        "dimrad-deadline-monitor",
        common.clone(),
        OnSuccess::Restart,
    ))?;
    if plan.shared_clock {
        let origin = (monotonic_ns() + STARTUP_MARGIN.as_nanos() as u64).to_string();
        for args in [
            &mut plan.radar_args,
            &mut plan.imu_args,
            &mut plan.worker_args,
        ] {
            args.extend(["--clock-origin-ns".into(), origin.clone()]);
        }
    }
    let mut worker_args = plan.worker_args.clone();
    worker_args.extend([
        "--radar-input".into(),
        match plan.radar_input {
            dsp_worker::RadarInput::Cube => "cube".into(),
            dsp_worker::RadarInput::Points => "points".into(),
        },
        "--model".into(),
        arg(&checked.worker.model),
    ]);
    worker_args.extend(tuning.worker_args.iter().cloned());
    if let Some(speed) = tuning.sim_speed {
        for reader_args in [&mut plan.radar_args, &mut plan.imu_args] {
            reader_args.extend(["--sim-speed".into(), speed.to_string()]);
        }
    }
    if tuning.radar_frames > 0 {
        plan.radar_args
            .extend(["--frames".into(), tuning.radar_frames.to_string()]);
    }
    supervisor.start(spec(
        &dir,
        "dimrad-dsp-worker",
        with_common(worker_args),
        OnSuccess::Restart,
    ))?;
    // The readers start once the worker listens, so that no frame is lost.
    let radar_topic = match plan.radar_input {
        dsp_worker::RadarInput::Cube => RadarCubeFrame::TOPIC,
        dsp_worker::RadarInput::Points => PointCloudFrame::TOPIC,
    };
    wait_until(
        &mut supervisor,
        &format!(
            "the DSP worker subscribing to {radar_topic} and {}",
            ImuSample::TOPIC
        ),
        || {
            let radar = match plan.radar_input {
                dsp_worker::RadarInput::Cube => ipc.connections::<RadarCubeFrame>()?,
                dsp_worker::RadarInput::Points => ipc.connections::<PointCloudFrame>()?,
            };
            Ok(radar.subscribers > 0 && ipc.connections::<ImuSample>()?.subscribers > 0)
        },
    )?;
    let readers = if plan.readers_finish {
        OnSuccess::Done
    } else {
        OnSuccess::Restart
    };
    supervisor.start(spec(
        &dir,
        "dimrad-imu-reader",
        with_common(plan.imu_args.clone()),
        readers,
    ))?;
    supervisor.start(ChildSpec {
        // A restarted radar reader continues after the latest event.
        resumes: true,
        ..spec(
            &dir,
            "dimrad-radar-reader",
            with_common(plan.radar_args.clone()),
            readers,
        )
    })?;
    Ok(StartedSystem {
        supervisor,
        readers_finish: plan.readers_finish,
    })
}

/// Before anything opens a service: removes what processes killed earlier
/// (`kill -9`, a crash, a power cut of a supervisor) left in iceoryx2 —
/// their nodes' ports and the services only they held, which may even have
/// another payload type or layout version than this build's — and says so.
pub fn clean_up_after_crashes(ipc: &IpcSettings) -> anyhow::Result<()> {
    let removed = remove_dead_nodes(ipc)?;
    if removed > 0 {
        tracing::warn!(
            removed,
            "start-up: cleaned the iceoryx2 resources that {removed} dead node(s) of earlier \
             processes left behind"
        );
    }
    Ok(())
}

/// How long a service left by a dead process may take to disappear (another
/// process may be cleaning the same dead node, or it died a moment ago).
const STALE_SERVICE_GRACE: Duration = Duration::from_secs(2);

/// Opens with `open`; while it fails (an incompatible service of a dead
/// process that is still being removed), cleans dead nodes again and
/// retries for up to [`STALE_SERVICE_GRACE`], then returns the last error.
pub fn open_after_cleanup<T, E: std::error::Error + Send + Sync + 'static>(
    ipc: &IpcSettings,
    mut open: impl FnMut() -> Result<T, E>,
) -> anyhow::Result<T> {
    let deadline = Instant::now() + STALE_SERVICE_GRACE;
    loop {
        match open() {
            Ok(opened) => return Ok(opened),
            Err(error) if Instant::now() >= deadline => return Err(error.into()),
            Err(error) => {
                tracing::debug!("{error}; cleaning dead nodes and retrying");
                std::thread::sleep(Duration::from_millis(100));
                clean_up_after_crashes(ipc)?;
            }
        }
    }
}

/// The services `dimrad run` starts, by their iceoryx2 node names (each
/// holds its [`InstanceLock`] of that name while it runs).
const SERVICE_NODES: [&str; 4] = [
    deadline_monitor::NODE_NAME,
    dsp_worker::NODE_NAME,
    imu_reader::NODE_NAME,
    radar_reader::NODE_NAME,
];

/// Makes this the one system of its deployment: takes the `dimrad run`
/// lock, and checks that no service of the deployment runs on its own
/// (under systemd, say), before anything is opened or cleaned.
fn claim_deployment(ipc: &IpcSettings) -> anyhow::Result<InstanceLock> {
    let system = InstanceLock::acquire(ipc, "dimrad run")?;
    for node in SERVICE_NODES {
        drop(InstanceLock::acquire(ipc, node)?);
    }
    Ok(system)
}

/// Runs `dimrad run`.
pub fn run(args: &RunArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let checked = check_settings(args)?;
    let ipc_settings = checked.ipc(&args.ipc);
    let _deployment = claim_deployment(&ipc_settings)?;
    let shutdown = Shutdown::install()?;
    clean_up_after_crashes(&ipc_settings)?;
    let ipc = Ipc::open(&ipc_settings, &format!("dimrad-run-{}", std::process::id()))?;
    let events = open_after_cleanup(&ipc_settings, || StairEvents::with_node(&ipc))?;
    let StartedSystem {
        mut supervisor,
        readers_finish,
    } = start_system(args, &checked, &ipc, &RunTuning::default())?;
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
