//! The bench's side of a reference peer: [`PeerLauncher`] starts the
//! bench's own executable as `reference-peer` (hidden from `--help`, see
//! [`crate::reference_peer`]) for every reference stream, and [`Peer`]
//! reads what the peer says on its stdout, one JSON object a line
//! ([`PeerMessage`]): when frame 0 is due and, at the end, how many frames
//! it sent. It reads those lines with timeouts, turns a failed, silent or
//! hung peer into an error that names the stream and quotes the peer's
//! stderr, and kills a peer that it gives up on (also when it is dropped on
//! an error path). The peer's stderr (its real-time set-up line and any
//! warning) is passed on to the bench's as it comes, as the services' is.

use std::ffi::OsString;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use dimrad_ipc::IpcSettings;
use dimrad_settings::{LoadedSettings, Settings};
use serde::{Deserialize, Serialize};

use crate::hop::{HopSchedule, ReferenceHop};

/// What a peer tells the bench, one JSON object a line on its stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PeerMessage {
    /// The sender is connected; frame 0 is due at `start_ns`
    /// (CLOCK_MONOTONIC).
    Ready {
        /// When frame 0 is due, ns.
        start_ns: u64,
    },
    /// Every frame went out.
    Done {
        /// Frames sent.
        frames_sent: u64,
    },
}

/// Starts peers for the reference streams of one service prefix.
#[derive(Debug, Clone)]
pub struct PeerLauncher {
    settings: IpcSettings,
    cube_samples: usize,
    loaded: LoadedSettings,
}

impl PeerLauncher {
    /// Peers for the streams under `settings` (the bench's own prefix),
    /// cube frames with `cube_samples` used samples, with the real-time
    /// settings of `loaded` (passed on to the peers as its file).
    pub fn new(settings: IpcSettings, cube_samples: usize, loaded: &LoadedSettings) -> Self {
        Self {
            settings,
            cube_samples,
            loaded: loaded.clone(),
        }
    }

    /// The IPC settings of the streams.
    pub fn settings(&self) -> &IpcSettings {
        &self.settings
    }

    /// The settings the real-time set-ups come from.
    pub fn document(&self) -> &Settings {
        &self.loaded.settings
    }

    /// Starts the peer that sends `hop` on `schedule` (for the Unix-socket
    /// stream: to the listening socket at the path, frames of the bytes).
    pub fn spawn(
        &self,
        hop: ReferenceHop,
        schedule: &HopSchedule,
        socket: Option<(&Path, usize)>,
    ) -> anyhow::Result<Peer> {
        let what = format!("the reference peer of the {} stream", hop.name());
        let exe = std::env::current_exe().context("cannot find the bench executable")?;
        let mut args: Vec<OsString> = vec![
            "reference-peer".into(),
            "--hop".into(),
            hop.name().into(),
            "--frames".into(),
            schedule.frames.to_string().into(),
            "--interval-ns".into(),
            schedule.interval.as_nanos().to_string().into(),
            "--iceoryx2-config".into(),
            self.settings.iceoryx2_config.clone().into(),
            "--ipc-prefix".into(),
            self.settings.service_prefix.clone().into(),
            "--cube-samples".into(),
            self.cube_samples.to_string().into(),
        ];
        if let Some(config) = self.loaded.path() {
            args.extend(["--config".into(), config.into()]);
        }
        if let Some(start_ns) = schedule.start_ns {
            args.extend(["--start-ns".into(), start_ns.to_string().into()]);
        }
        if let Some((path, frame_bytes)) = socket {
            args.extend([
                "--socket".into(),
                path.into(),
                "--frame-bytes".into(),
                frame_bytes.to_string().into(),
            ]);
        }
        let mut command = Command::new(&exe);
        command.args(&args);
        Peer::start(command, what).with_context(|| format!("cannot start {}", exe.display()))
    }
}

/// A running peer; killed if it is still running when dropped.
#[derive(Debug)]
pub struct Peer {
    child: Child,
    lines: mpsc::Receiver<std::io::Result<String>>,
    stderr: Option<JoinHandle<String>>,
    what: String,
    status: Option<ExitStatus>,
}

/// Lines of a failed peer's stderr quoted in the error.
const STDERR_LINES: usize = 12;
/// How long a failed peer's stderr may take to end after its exit.
const STDERR_WAIT: Duration = Duration::from_secs(1);

impl Peer {
    /// Starts `command` (its stdio piped) as the peer described by `what`.
    fn start(mut command: Command, what: String) -> anyhow::Result<Self> {
        let mut child = command
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {what}"))?;
        let (Some(stdout), Some(stderr)) = (child.stdout.take(), child.stderr.take()) else {
            let _ = child.kill();
            let _ = child.wait();
            anyhow::bail!("{what} has no stdout or stderr pipe");
        };
        let (lines_tx, lines) = mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("ref-peer-stdout".into())
            .spawn(move || {
                for line in BufReader::new(stdout).lines() {
                    if lines_tx.send(line).is_err() {
                        break;
                    }
                }
            })
            .and_then(|_| {
                std::thread::Builder::new()
                    .name("ref-peer-stderr".into())
                    .spawn(move || {
                        let mut text = String::new();
                        for line in BufReader::new(stderr).lines() {
                            let Ok(line) = line else { break };
                            let _ = writeln!(std::io::stderr(), "{line}");
                            text.push_str(&line);
                            text.push('\n');
                        }
                        text
                    })
            });
        let stderr = match spawned {
            Ok(stderr) => stderr,
            Err(error) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(error).context(format!("cannot start the readers of {what}"));
            }
        };
        Ok(Self {
            child,
            lines,
            stderr: Some(stderr),
            what,
            status: None,
        })
    }

    /// Waits up to `timeout` for the peer's next message.
    fn next_message(&mut self, timeout: Duration, expected: &str) -> anyhow::Result<PeerMessage> {
        match self.lines.recv_timeout(timeout) {
            Ok(Ok(line)) => serde_json::from_str(&line).map_err(|error| {
                self.failure(&format!("said {line:?} instead of {expected} ({error})"))
            }),
            Ok(Err(error)) => Err(self.failure(&format!("cannot be read ({error})"))),
            Err(mpsc::RecvTimeoutError::Timeout) => Err(self.failure(&format!(
                "did not say {expected} within {:.1} s",
                timeout.as_secs_f64()
            ))),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                Err(self.failure(&format!("ended before it said {expected}")))
            }
        }
    }

    /// Waits up to `timeout` for the peer to be ready; returns when frame 0
    /// is due (CLOCK_MONOTONIC ns).
    pub fn ready(&mut self, timeout: Duration) -> anyhow::Result<u64> {
        match self.next_message(timeout, "it is ready")? {
            PeerMessage::Ready { start_ns } => Ok(start_ns),
            other => Err(self.failure(&format!("said {other:?} before it was ready"))),
        }
    }

    /// The peer's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the peer process has ended (without blocking).
    pub fn has_exited(&mut self) -> anyhow::Result<bool> {
        if self.status.is_none() {
            self.status = self
                .child
                .try_wait()
                .with_context(|| format!("cannot query {}", self.what))?;
        }
        Ok(self.status.is_some())
    }

    /// Waits up to `timeout` for the peer's last message and its exit;
    /// returns the frames it sent. A peer that fails, says something else
    /// or takes longer is an error (and is killed).
    pub fn finish(mut self, timeout: Duration) -> anyhow::Result<u64> {
        let give_up = Instant::now() + timeout;
        let frames_sent = match self.next_message(timeout, "it is done")? {
            PeerMessage::Done { frames_sent } => frames_sent,
            other => return Err(self.failure(&format!("said {other:?} at the end"))),
        };
        while !self.has_exited()? {
            if Instant::now() > give_up {
                return Err(self.failure("did not exit after its last frame"));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        match self.status {
            Some(status) if status.success() => Ok(frames_sent),
            _ => Err(self.failure("failed after its last frame")),
        }
    }

    /// Kills the peer if it still runs and describes its failure: `what`,
    /// its exit status and the end of its stderr.
    pub fn failure(&mut self, what: &str) -> anyhow::Error {
        self.stop();
        let status = match self.status {
            Some(status) => format!("{status}"),
            None => "status unknown".into(),
        };
        // The pipe ends with the peer (a process it started could keep it
        // open: then its stderr is not waited for).
        let give_up = Instant::now() + STDERR_WAIT;
        while self
            .stderr
            .as_ref()
            .is_some_and(|reader| !reader.is_finished())
            && Instant::now() < give_up
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        let stderr = match self.stderr.take() {
            Some(reader) if reader.is_finished() => reader.join().unwrap_or_default(),
            Some(_) => "(its stderr is still open)".into(),
            None => String::new(),
        };
        let lines: Vec<&str> = stderr.lines().collect();
        let tail = lines[lines.len().saturating_sub(STDERR_LINES)..].join("\n");
        if tail.is_empty() {
            anyhow::anyhow!("{} {what} ({status}, nothing on stderr)", self.what)
        } else {
            anyhow::anyhow!("{} {what} ({status}); its stderr:\n{tail}", self.what)
        }
    }

    /// Kills the peer unless it has ended, and reaps it.
    fn stop(&mut self) {
        if self.status.is_none() {
            if let Ok(None) = self.child.try_wait() {
                let _ = self.child.kill();
            }
            self.status = self.child.wait().ok();
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shell(script: &str) -> Peer {
        let mut command = Command::new("sh");
        command.args(["-c", script]);
        Peer::start(command, "the test peer".into()).unwrap()
    }

    #[test]
    fn a_silent_peer_times_out_and_is_killed() {
        let mut peer = shell("sleep 30");
        let error = peer.ready(Duration::from_millis(200)).unwrap_err();
        let message = format!("{error:#}");
        assert!(
            message.contains("the test peer did not say it is ready"),
            "{message}"
        );
        assert!(message.contains("SIGKILL"), "{message}");
        assert!(peer.has_exited().unwrap());
    }

    #[test]
    fn a_failing_peer_is_reported_with_its_stderr() {
        let mut peer = shell("echo 'error: no shared memory' >&2; exit 3");
        let message = format!("{:#}", peer.ready(Duration::from_secs(10)).unwrap_err());
        assert!(
            message.contains("ended before it said it is ready"),
            "{message}"
        );
        assert!(message.contains("exit status: 3"), "{message}");
        assert!(message.contains("error: no shared memory"), "{message}");
    }

    #[test]
    fn a_peer_saying_something_else_is_an_error() {
        let mut peer = shell("echo hello; sleep 30");
        let message = format!("{:#}", peer.ready(Duration::from_secs(10)).unwrap_err());
        assert!(
            message.contains("said \"hello\" instead of it is ready"),
            "{message}"
        );
    }

    #[test]
    fn a_well_behaved_peer_reports_its_frames() {
        let mut peer =
            shell(r#"echo '{"ready":{"start_ns":42}}'; echo '{"done":{"frames_sent":7}}'"#);
        assert_eq!(peer.ready(Duration::from_secs(10)).unwrap(), 42);
        assert_eq!(peer.finish(Duration::from_secs(10)).unwrap(), 7);
    }
}
