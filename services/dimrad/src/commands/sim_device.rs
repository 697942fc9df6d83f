//! `dimrad sim device iwr1642|dca1000|wt901`: one emulated sensor of
//! `dimrad-devices` streaming a simulated approach, on the interface the
//! real one has (pseudo-terminals, loopback UDP), so that `dimrad run
//! --source uart|dca1000` runs the real device code without hardware. It
//! prints the settings that point the readers at it, and runs until
//! SIGINT/SIGTERM or `--duration-s`.

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use dimrad_core::tlv::SdkVersion;
use dimrad_devices::dca1000::{Dca1000Emulator, Dca1000Options, DEFAULT_PAYLOAD_BYTES};
use dimrad_devices::iwr1642::{CliReplies, Iwr1642Emulator, Iwr1642Options};
use dimrad_devices::iwr1642_sim::SimulatedPointClouds;
use dimrad_devices::wt901::{encode_sample, Wt901Emulator};
use dimrad_dsp::DspConfig;
use dimrad_runtime::runtime::Shutdown;
use dimrad_sim::live::{LiveSimSettings, LiveSimulation};
use dimrad_sim::params::SimParams;
// The Table I profile, built in, as the shipped config/iwr1642_dimrad.cfg.
use dimrad_sim::simulation::DEFAULT_CFG;

/// Which sensor to emulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceKind {
    /// The IWR1642 running the mmWave demo: CLI and data port
    /// (pseudo-terminals), point clouds of the simulation through the DSP
    /// chain.
    Iwr1642,
    /// The DCA1000: the simulation's raw frames as raw-mode UDP to a
    /// loopback address.
    Dca1000,
    /// The WT901 IMU on a pseudo-terminal: the simulation's IMU samples.
    Wt901,
}

/// Arguments of `dimrad sim device`.
#[derive(Debug, clap::Args)]
pub struct SimDeviceArgs {
    /// The sensor.
    #[arg(value_enum)]
    pub device: DeviceKind,
    /// Directory of the pseudo-terminal paths (iwr1642: `cli`, `data`;
    /// wt901: `wt901`); default: a new temporary directory.
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// dca1000: where the board sends (a loopback address: the radar
    /// reader's `[radar_reader.dca1000] bind`).
    #[arg(long, default_value = "127.0.0.1:4098")]
    pub target: SocketAddr,
    /// dca1000: frames to stream (then the board stops).
    #[arg(long, default_value_t = 600)]
    pub frames: usize,
    /// Seed of the simulated approaches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
}

/// The simulation of `[sim]`'s defaults with `seed`, approach after
/// approach, with the built-in profile.
fn simulation_settings(seed: u64) -> (LiveSimSettings, SimParams) {
    let settings = LiveSimSettings {
        seed,
        ..LiveSimSettings::default()
    };
    let params = settings.apply(SimParams::default());
    (settings, params)
}

/// A running emulated device (kept alive until the command ends).
enum Running {
    /// A device on pseudo-terminals, running until dropped.
    Pty { _device: Box<dyn std::any::Any> },
    /// The board, which ends after its frames.
    Dca1000(Dca1000Emulator),
}

/// Runs `dimrad sim device`.
pub fn run(args: &SimDeviceArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.duration_s.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        bail!("--duration-s must be a positive number of seconds");
    }
    let dir = args.dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("dimrad-device-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = emulate(args, &dir, out);
    if args.dir.is_none() {
        // The emulators removed their paths; the directory was ours.
        let _ = std::fs::remove_dir(&dir);
    }
    result
}

/// Starts the device with its paths in `dir` and runs it.
fn emulate(args: &SimDeviceArgs, dir: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let shutdown = Shutdown::install()?;
    let (settings, params) = simulation_settings(args.seed);
    let running = match args.device {
        DeviceKind::Iwr1642 => {
            let (cli, data) = (dir.join("cli"), dir.join("data"));
            let frames = SimulatedPointClouds::new(
                DEFAULT_CFG,
                "built-in profile",
                &params,
                &settings,
                &DspConfig::default(),
                SdkVersion::from_word(0x0306_0000),
            )?;
            let period = Duration::from_secs_f64(frames_period_s(&settings, &params)?);
            let device = Iwr1642Emulator::start(
                &cli,
                &data,
                Iwr1642Options {
                    reject_command: None,
                    replies: CliReplies::Prompt,
                    frame_period: period,
                    data_baud: 921_600,
                    frames: frames.into_frame_bytes(),
                },
            )
            .with_context(|| format!("cannot open the pseudo-terminals in {}", dir.display()))?;
            writeln!(
                out,
                "IWR1642 (mmWave demo, SDK 3.6) emulated: CLI port {}, data port {}\n\
                 settings for `dimrad run --source uart`:\n\
                 [radar_reader.uart]\ncli_port = \"{}\"\ndata_port = \"{}\"",
                cli.display(),
                data.display(),
                cli.display(),
                data.display()
            )?;
            Running::Pty {
                _device: Box::new(device),
            }
        }
        DeviceKind::Dca1000 => {
            let (stream, frame_bytes) = raw_stream(&settings, &params, args.frames)?;
            let period = frames_period_s(&settings, &params)?;
            let device = Dca1000Emulator::start(
                stream,
                Dca1000Options {
                    target: args.target,
                    frame_bytes,
                    frame_period: Duration::from_secs_f64(period),
                    payload_bytes: DEFAULT_PAYLOAD_BYTES,
                    drop_sequences: Default::default(),
                    swap_after_sequences: Default::default(),
                },
            )?;
            writeln!(
                out,
                "DCA1000 emulated: {} raw frames of {frame_bytes} bytes to {}\n\
                 settings for `dimrad run --source dca1000`:\n\
                 [radar_reader.dca1000]\nbind = \"{}\"\nsource = \"127.0.0.1:0\"",
                args.frames, args.target, args.target
            )?;
            Running::Dca1000(device)
        }
        DeviceKind::Wt901 => {
            let port = dir.join("wt901");
            let mut live =
                LiveSimulation::new(DEFAULT_CFG, "built-in profile", &params, &settings)?;
            let rate_hz = live.simulation().params().imu.rate_hz;
            let device = Wt901Emulator::start(
                &port,
                Duration::from_secs_f64(1.0 / rate_hz),
                u64::MAX,
                Box::new(move |_| {
                    live.next_imu_sample()
                        .map(|sample| encode_sample(&sample))
                        .unwrap_or_default()
                }),
            )
            .with_context(|| format!("cannot open the pseudo-terminal {}", port.display()))?;
            writeln!(
                out,
                "WT901 emulated at {rate_hz} Hz: port {}\n\
                 settings for `dimrad run --source uart|dca1000`:\n\
                 [imu_reader]\nport = \"{}\"",
                port.display(),
                port.display()
            )?;
            Running::Pty {
                _device: Box::new(device),
            }
        }
    };
    out.flush()?;
    let start = Instant::now();
    while !shutdown.is_requested()
        && !args
            .duration_s
            .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
    {
        if let Running::Dca1000(board) = &running {
            if board.frames_sent() >= args.frames as u64 {
                writeln!(out, "DCA1000: all {} frames sent", args.frames)?;
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(running);
    Ok(())
}

/// The frame period of the simulated radar.
fn frames_period_s(settings: &LiveSimSettings, params: &SimParams) -> anyhow::Result<f64> {
    let live = LiveSimulation::new(DEFAULT_CFG, "built-in profile", params, settings)?;
    Ok(live.simulation().frame_period_s())
}

/// `frames` raw frames of the simulation, back to back (`adc_data.bin`
/// format), and the bytes of one.
fn raw_stream(
    settings: &LiveSimSettings,
    params: &SimParams,
    frames: usize,
) -> anyhow::Result<(Vec<u8>, usize)> {
    let mut live = LiveSimulation::new(DEFAULT_CFG, "built-in profile", params, settings)?;
    let mut cube = live.simulation().new_cube();
    let frame_bytes = cube.layout().frame_bytes();
    let mut stream = vec![0u8; frames * frame_bytes];
    for frame in stream.chunks_mut(frame_bytes) {
        if live.next_frame_into(cube.as_mut_slice()).is_none() {
            bail!("the simulation ended before {frames} frames");
        }
        dimrad_core::dca1000::encode_frame(&cube, frame)?;
    }
    Ok((stream, frame_bytes))
}
