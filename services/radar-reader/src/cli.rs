//! The command line of `dimrad-radar-reader` and how its options override
//! `[radar_reader]`.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_runtime::startup::Started;
use dimrad_settings::cli::{given_over, ConfigArg, SimOverrides};

use crate::common::{ResumePoint, RunOptions};
use crate::settings::ReplayFile;
use crate::settings::{RadarReaderSettings, SourceChoice};

/// DimRad's radar reader.
#[derive(Debug, Parser)]
#[command(name = "dimrad-radar-reader", version)]
pub struct Args {
    /// The settings file (this process uses [radar_reader], [sim], [ipc]
    /// and [realtime]).
    #[command(flatten)]
    pub config: ConfigArg,
    /// The source (overrides [radar_reader] source).
    #[arg(long, value_enum)]
    pub source: Option<SourceChoice>,
    /// The radar .cfg sent to the device (overrides radar_cfg).
    #[arg(long)]
    pub radar_cfg: Option<PathBuf>,
    /// The IWR1642's CLI port (overrides [radar_reader.uart] cli_port).
    #[arg(long)]
    pub cli_port: Option<PathBuf>,
    /// The IWR1642's data port (overrides [radar_reader.uart] data_port).
    #[arg(long)]
    pub data_port: Option<PathBuf>,
    /// CLI reply timeout in ms (overrides reply_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    pub reply_timeout_ms: Option<u64>,
    /// Data-port silence in ms that counts as device loss (overrides data_timeout_ms).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    pub data_timeout_ms: Option<u64>,
    /// Address the DCA1000 stream arrives on (overrides [radar_reader.dca1000] bind).
    #[arg(long)]
    pub dca_bind: Option<SocketAddr>,
    /// The only sender taken, port 0 for any port (overrides [radar_reader.dca1000] source).
    #[arg(long)]
    pub dca_source: Option<SocketAddr>,
    /// The recording to replay (overrides [radar_reader.replay] recording).
    #[arg(long)]
    pub recording: Option<PathBuf>,
    /// Which capture of the recording to replay.
    #[arg(long, value_enum)]
    pub replay_file: Option<ReplayFile>,
    /// Replay or simulate as fast as possible instead of at the frame period.
    #[arg(long)]
    pub no_pace: bool,
    /// Overrides of [sim].
    #[command(flatten)]
    pub sim: SimOverrides,
    /// Stop after this many frames (default: run until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    pub frames: u64,
    /// Sensor-clock time in ns of the replay's or simulation's t = 0 (default: now).
    #[arg(long)]
    pub clock_origin_ns: Option<u64>,
    /// A restart: continue after this frame index (the latest stair event
    /// before the restart; passed by `dimrad run`).
    #[arg(long, requires = "resume_seen_ns")]
    pub resume_after_frame: Option<u64>,
    /// CLOCK_MONOTONIC ns when that event was seen.
    #[arg(long, requires = "resume_after_frame")]
    pub resume_seen_ns: Option<u64>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub ipc: IpcOverrides,
}

impl Args {
    /// `[radar_reader]` of the settings file with the options given
    /// written over it.
    pub fn reader_settings(&self, file: &RadarReaderSettings) -> RadarReaderSettings {
        let mut reader = file.clone();
        given_over(&mut reader.source, &self.source);
        given_over(&mut reader.radar_cfg, &self.radar_cfg);
        given_over(&mut reader.uart.cli_port, &self.cli_port);
        given_over(&mut reader.uart.data_port, &self.data_port);
        given_over(&mut reader.uart.reply_timeout_ms, &self.reply_timeout_ms);
        given_over(&mut reader.uart.data_timeout_ms, &self.data_timeout_ms);
        given_over(&mut reader.dca1000.bind, &self.dca_bind);
        given_over(&mut reader.dca1000.source, &self.dca_source);
        given_over(&mut reader.replay.recording, &self.recording);
        given_over(&mut reader.replay.file, &self.replay_file);
        if self.no_pace {
            reader.replay.pace = false;
            reader.sim.pace = false;
        }
        self.sim.apply(&mut reader.sim);
        reader
    }

    /// The reader's run options: the start-up's, then these options'.
    pub fn run_options(&self, started: Started) -> RunOptions {
        RunOptions {
            ipc: started.ipc,
            shutdown: started.shutdown,
            max_frames: self.frames,
            clock_origin_ns: self.clock_origin_ns,
            resume: self.resume_after_frame.zip(self.resume_seen_ns).map(
                |(after_frame, seen_ns)| ResumePoint {
                    after_frame,
                    seen_ns,
                },
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_given_override_the_file_and_the_rest_is_kept() {
        let file = RadarReaderSettings::default();
        let args = Args::try_parse_from([
            "dimrad-radar-reader",
            "--source",
            "replay",
            "--data-port",
            "/dev/ttyACM1",
            "--dca-bind",
            "127.0.0.1:4098",
            "--no-pace",
            "--sim-seed",
            "7",
            "--sim-speed",
            "2.5",
        ])
        .unwrap();
        let reader = args.reader_settings(&file);
        assert_eq!(reader.source, SourceChoice::Replay);
        assert_eq!(reader.uart.data_port, PathBuf::from("/dev/ttyACM1"));
        assert_eq!(reader.uart.cli_port, file.uart.cli_port);
        assert_eq!(reader.dca1000.bind, "127.0.0.1:4098".parse().unwrap());
        assert!(!reader.replay.pace && !reader.sim.pace);
        assert_eq!((reader.sim.seed, reader.sim.speed), (7, 2.5));
        assert_eq!(reader.radar_cfg, file.radar_cfg);
        let none = Args::try_parse_from(["dimrad-radar-reader"]).unwrap();
        assert_eq!(none.reader_settings(&file), file);
    }

    #[test]
    fn a_resume_point_needs_both_options() {
        let started = || Started {
            ipc: dimrad_ipc::IpcSettings::default(),
            shutdown: dimrad_runtime::runtime::Shutdown::new(),
        };
        assert!(Args::try_parse_from(["r", "--resume-after-frame", "5"]).is_err());
        let args =
            Args::try_parse_from(["r", "--resume-after-frame", "5", "--resume-seen-ns", "9"])
                .unwrap();
        assert_eq!(
            args.run_options(started()).resume,
            Some(ResumePoint {
                after_frame: 5,
                seen_ns: 9
            })
        );
        let args = Args::try_parse_from(["r"]).unwrap();
        assert_eq!(args.run_options(started()).resume, None);
    }
}
