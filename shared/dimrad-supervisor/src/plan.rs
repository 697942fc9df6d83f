//! How each process of one run is started: the options of the readers and
//! the worker for a replay, the simulator or live sensors, and those every
//! process gets.

use std::path::Path;
use std::time::Duration;

use anyhow::bail;
use dimrad_ipc::IpcSettings;
use dimrad_recording::Recording;
use dimrad_settings::LoadedSettings;
use dimrad_sim::live::LiveSimSettings;

/// How the processes of one run are started.
pub struct Plan {
    pub radar_input: dsp_worker::RadarInput,
    pub radar_args: Vec<String>,
    pub imu_args: Vec<String>,
    pub worker_args: Vec<String>,
    /// Replays and simulations end (live sensors do not).
    pub readers_finish: bool,
    /// Both readers and the worker get one clock origin: the chain then
    /// sees the recording's (simulation's) own times, as `dimrad replay`.
    pub shared_clock: bool,
    /// How far the readers' origin lies after the worker's, ns: a
    /// recording with a worker state is timed as the live system timed it.
    pub reader_clock_shift_ns: u64,
}

/// How far in the future the shared clock origin lies when the worker
/// starts: time for it and the readers to come up before the first frame.
pub const STARTUP_MARGIN: Duration = Duration::from_millis(1500);

/// One command-line argument from a path or string.
pub fn arg(value: impl AsRef<std::ffi::OsStr>) -> String {
    value.as_ref().to_string_lossy().into_owned()
}

/// The readers replay the recording at `dir` (paced at its times unless
/// `pace` is false).
pub fn replay_plan(dir: &Path, pace: bool) -> anyhow::Result<Plan> {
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
    let mut worker_args = vec![
        "--radar-cfg".into(),
        arg(recording.radar_cfg_path()),
        "--mount-height-cm".into(),
        recording.meta.mount_height_cm.to_string(),
        "--mount-tilt-deg".into(),
        recording.meta.mount_tilt_deg.to_string(),
    ];
    // A recording begun in the middle of a run: the worker starts from the
    // live chain's state, and the frames keep their live times.
    let mut reader_clock_shift_ns = 0;
    if let (Some(path), Some(saved)) = (&recording.worker_state, recording.read_worker_state()?) {
        worker_args.extend(["--restore-state".into(), arg(path)]);
        reader_clock_shift_ns = saved.first_frame_offset_ns;
    }
    Ok(Plan {
        radar_input,
        radar_args,
        imu_args,
        worker_args,
        readers_finish: true,
        shared_clock: true,
        reader_clock_shift_ns,
    })
}

/// The simulated sensors of `[sim]`: both readers' `sim` sources.
pub fn sim_plan(sim: &LiveSimSettings, seed: Option<u64>, pace: bool) -> anyhow::Result<Plan> {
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
        reader_clock_shift_ns: 0,
    })
}

/// Live sensors: the radar reader's `radar_source`, the IMU on its serial
/// port.
pub fn live_plan(radar_source: &str, radar_input: dsp_worker::RadarInput) -> Plan {
    Plan {
        radar_input,
        radar_args: vec!["--source".into(), radar_source.into()],
        imu_args: vec!["--source".into(), "serial".into()],
        worker_args: Vec::new(),
        readers_finish: false,
        shared_clock: false,
        reader_clock_shift_ns: 0,
    }
}

/// The options every process of the run gets: the settings file (none
/// when the settings are the built-in ones, which every process then
/// takes too) and the IPC settings.
pub fn common_args(settings: &LoadedSettings, ipc: &IpcSettings) -> Vec<String> {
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
