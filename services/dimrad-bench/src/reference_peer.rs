//! The other process of a reference hop: `dimrad bench reference-peer`
//! (hidden from `--help`), which the bench starts from its own executable
//! for every reference stream ([`crate::peer::PeerLauncher`]). The peer
//! first makes the real-time set-up of the service that sends the stream
//! in the pipeline ([`ReferenceHop::stands_in_for`]: the same `[realtime]`
//! and `[<service>.realtime]` of the bench's settings file, so that
//! reference and pipeline hops run under the same conditions), then sends
//! the stream with [`crate::hop_sender`] and tells the bench on its stdout
//! ([`PeerMessage`]) when frame 0 is due and how many frames it sent.

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{ImuSample, RadarCubeFrame};
use dimrad_ipc::IpcSettings;
use dimrad_runtime::realtime::{set_up_standing_in, Inheritance};
use dimrad_settings::LoadedSettings;

use crate::args::MAX_BENCH_FRAMES;
use crate::hop::{HopSchedule, ReferenceHop};
use crate::hop_sender::{send_iceoryx2, send_unix_socket};
use crate::peer::PeerMessage;

/// Arguments of the hidden `dimrad bench reference-peer`: one reference
/// stream to send (the bench fills them in; not meant to be typed).
#[derive(Debug, clap::Args)]
pub struct ReferencePeerArgs {
    /// Which stream.
    #[arg(long, value_enum)]
    pub hop: ReferenceHop,
    /// Frames to send.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_BENCH_FRAMES))]
    pub frames: u64,
    /// Time between two frames, ns.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub interval_ns: u64,
    /// When frame 0 is due, CLOCK_MONOTONIC ns (default: shortly after
    /// this peer is ready).
    #[arg(long)]
    pub start_ns: Option<u64>,
    /// The iceoryx2 configuration file (iceoryx2 streams).
    #[arg(long)]
    pub iceoryx2_config: Option<PathBuf>,
    /// The bench's service prefix for the reference streams (iceoryx2
    /// streams).
    #[arg(long)]
    pub ipc_prefix: Option<String>,
    /// Used samples of a radar cube frame (the cube stream).
    #[arg(long, default_value_t = 0,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1 << 24))]
    pub cube_samples: usize,
    /// The bench's listening socket (the Unix-socket stream).
    #[arg(long, required_if_eq("hop", "unix-socket"))]
    pub socket: Option<PathBuf>,
    /// Bytes per frame (the Unix-socket stream).
    #[arg(long, default_value_t = 8,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1 << 26))]
    pub frame_bytes: usize,
    /// The DimRad settings file whose `[realtime]` and
    /// `[<service>.realtime]` apply (none: the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

fn tell(out: &mut dyn Write, message: PeerMessage) -> anyhow::Result<()> {
    serde_json::to_writer(&mut *out, &message)?;
    writeln!(out)?;
    out.flush().context("cannot write to the bench (stdout)")
}

/// Runs `dimrad bench reference-peer`: makes the real-time set-up of the
/// service it stands in for, then sends the stream of `args`.
pub fn run_peer(args: &ReferencePeerArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let service = args.hop.stands_in_for();
    let document = LoadedSettings::load(args.config.as_deref())?.settings;
    set_up_standing_in(
        service,
        &format!("dimrad bench reference-peer {}", args.hop.name()),
        &document.realtime_settings(service)?,
        Inheritance::Inherited,
    );
    let schedule = HopSchedule {
        frames: args.frames,
        interval: Duration::from_nanos(args.interval_ns),
        start_ns: args.start_ns,
    };
    let mut ready = |start_ns| tell(out, PeerMessage::Ready { start_ns });
    let settings = || -> anyhow::Result<IpcSettings> {
        match (&args.iceoryx2_config, &args.ipc_prefix) {
            (Some(iceoryx2_config), Some(prefix)) => Ok(IpcSettings {
                iceoryx2_config: iceoryx2_config.clone(),
                service_prefix: prefix.clone(),
                transport: dimrad_ipc::Transport::SharedMemory,
            }),
            _ => anyhow::bail!("an iceoryx2 stream needs --iceoryx2-config and --ipc-prefix"),
        }
    };
    let frames_sent = match args.hop {
        ReferenceHop::Iceoryx2Cube => {
            send_iceoryx2::<RadarCubeFrame>(&settings()?, schedule, args.cube_samples, &mut ready)?
        }
        ReferenceHop::Iceoryx2Imu => {
            send_iceoryx2::<ImuSample>(&settings()?, schedule, args.cube_samples, &mut ready)?
        }
        ReferenceHop::Iceoryx2Event => {
            send_iceoryx2::<StairEvent>(&settings()?, schedule, args.cube_samples, &mut ready)?
        }
        ReferenceHop::UnixSocket => {
            let path = args
                .socket
                .as_deref()
                .context("the Unix-socket stream needs --socket")?;
            let mut stream = UnixStream::connect(path)
                .with_context(|| format!("cannot connect to {}", path.display()))?;
            send_unix_socket(&mut stream, args.frame_bytes, schedule, &mut ready)?
        }
    };
    tell(out, PeerMessage::Done { frames_sent })
}
