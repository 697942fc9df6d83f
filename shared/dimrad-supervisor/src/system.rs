//! Starting the whole system as `dimrad run` and the latency bench do: the
//! settings checked first, then the deadline monitor, the DSP worker and,
//! once the worker listens, the two readers, under one [`Supervisor`].

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::bail;
use dimrad_ipc::payload::{ImuSample, Payload, PointCloudFrame, RadarCubeFrame};
use dimrad_ipc::trace::monotonic_ns;
use dimrad_ipc::{Ipc, IpcSettings};
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::LoadedSettings;

use crate::binaries::{ensure_binaries, own_dir, BRIDGE_BINARY, SERVICE_BINARIES};
use crate::plan::{arg, common_args, live_plan, replay_plan, sim_plan, STARTUP_MARGIN};
use crate::supervisor::{ChildSpec, OnSuccess, Supervisor};

/// Where the sensor data comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// Simulated sensors, no hardware: both readers' `sim` sources ([sim]).
    Sim,
    /// The IWR1642's UART (point clouds) and the WT901 IMU.
    Uart,
    /// The DCA1000's raw ADC stream and the WT901 IMU.
    Dca1000,
    /// A recording directory (--recording), paced at its frame times.
    Replay,
}

/// Where the sensor data of a run comes from, and how it is paced.
#[derive(Debug, Clone)]
pub struct SystemSource {
    /// The sensors.
    pub source: Source,
    /// The recording of [`Source::Replay`].
    pub recording: Option<PathBuf>,
    /// Replays and simulations at their own times (false: as fast as the
    /// readers can).
    pub pace: bool,
    /// Seed of the simulation (overrides `[sim] seed`).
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
    pub fn ipc(&self, overrides: &IpcOverrides) -> IpcSettings {
        self.loaded.settings.ipc.resolve(overrides)
    }
}

/// Checks the settings document `loaded`, applies a `model` given on the
/// command line ("" for none) to the worker's section and loads its model.
pub fn check_settings(
    loaded: LoadedSettings,
    model: Option<&str>,
) -> anyhow::Result<CheckedSettings> {
    let mut worker = loaded.settings.dsp_worker.clone();
    if let Some(model) = model {
        worker.model = PathBuf::from(model);
    }
    dsp_worker::load_network(&worker)?;
    Ok(CheckedSettings { loaded, worker })
}

fn spec(
    dir: &std::path::Path,
    name: &'static str,
    args: Vec<String>,
    on_success: OnSuccess,
) -> ChildSpec {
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

/// What a caller changes in the processes it starts: the bridge of
/// `dimrad run --bridge`, and the latency bench's tuning.
#[derive(Debug, Clone, Default)]
pub struct RunTuning {
    /// Also start `dimrad-bridge` (zenoh, `[bridge]`), supervised as the
    /// other services.
    pub bridge: bool,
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

/// Starts the four processes in order (monitor, the bridge when asked,
/// worker, then the readers once the worker listens) on `source`, with the settings `checked` and
/// the IPC settings `ipc_settings` in force. Subscribe to the outputs
/// through `ipc` before calling it, so that no event is missed.
pub fn start_system(
    source: &SystemSource,
    checked: &CheckedSettings,
    ipc_settings: &IpcSettings,
    ipc: &Ipc,
    tuning: &RunTuning,
) -> anyhow::Result<StartedSystem> {
    let dir = own_dir()?;
    ensure_binaries(&dir, &SERVICE_BINARIES)?;
    if tuning.bridge {
        ensure_binaries(&dir, &[BRIDGE_BINARY])?;
    }
    let mut plan = match source.source {
        Source::Replay => {
            let Some(recording) = &source.recording else {
                bail!("--source replay needs --recording DIR");
            };
            replay_plan(recording, source.pace)?
        }
        Source::Sim => sim_plan(&checked.loaded.settings.sim, source.seed, source.pace)?,
        Source::Uart => live_plan("uart", dsp_worker::RadarInput::Points),
        Source::Dca1000 => live_plan("dca1000", dsp_worker::RadarInput::Cube),
    };
    let common = common_args(&checked.loaded, ipc_settings);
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
    if tuning.bridge {
        // At normal priority, after the monitor: it sees the first reports.
        supervisor.start(spec(
            &dir,
            BRIDGE_BINARY,
            common.clone(),
            OnSuccess::Restart,
        ))?;
    }
    if plan.shared_clock {
        let origin_ns = monotonic_ns() + STARTUP_MARGIN.as_nanos() as u64;
        let readers_origin = (origin_ns + plan.reader_clock_shift_ns).to_string();
        for args in [&mut plan.radar_args, &mut plan.imu_args] {
            args.extend(["--clock-origin-ns".into(), readers_origin.clone()]);
        }
        plan.worker_args
            .extend(["--clock-origin-ns".into(), origin_ns.to_string()]);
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
