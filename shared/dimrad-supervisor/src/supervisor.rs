//! Starting, watching and stopping DimRad's service processes.
//!
//! [`Supervisor`] starts each [`ChildSpec`], reaps every child that exits
//! (`waitpid` through [`std::process::Child::try_wait`]: a zombie would keep
//! its iceoryx2 node looking alive), cleans the stale iceoryx2 resources a
//! dead child left (dead-node cleanup), and restarts it with exponential
//! backoff. A child that finishes its work (a reader at the end of a
//! replay) is not restarted, nor one that ended its stream on bad input
//! (exit code [`STREAM_ENDED_EXIT_CODE`]: a restart would meet the same
//! data). A restarted radar reader is told where the system was
//! ([`Supervisor::follow_events`]: the latest stair event), so that its
//! frame indices go on from there (docs/sensors.md, "Frame indices").
//! [`Supervisor::stop`] sends SIGTERM to all, waits, and kills any that
//! hang.

use std::os::fd::AsFd;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::housekeeping::remove_dead_nodes;
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::trace::monotonic_ns;
use dimrad_ipc::{Ipc, IpcSettings};
use dimrad_runtime::runtime::{Backoff, STREAM_ENDED_EXIT_CODE};

/// How long a child must have run for its restart backoff to start over.
const STABLE_RUN: Duration = Duration::from_secs(5);
/// How long a child may take to stop after SIGTERM before SIGKILL.
const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// What to do when a child exits by itself with success.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnSuccess {
    /// Its work is done (a replaying reader): leave it stopped.
    Done,
    /// It must never stop (worker, monitor, live readers): restart it.
    Restart,
}

/// One service process to run.
#[derive(Debug, Clone)]
pub struct ChildSpec {
    /// Short name for logs (the binary's name).
    pub name: &'static str,
    /// The executable.
    pub exe: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
    /// What a successful exit means.
    pub on_success: OnSuccess,
    /// A restart gets `--resume-after-frame N --resume-seen-ns T`: the
    /// latest stair event seen (the radar reader).
    pub resumes: bool,
}

#[derive(Debug)]
enum State {
    Running {
        child: Child,
        since: Instant,
    },
    Waiting {
        restart_at: Instant,
    },
    Done,
    /// Exited with [`STREAM_ENDED_EXIT_CODE`]: its input ended on bad data.
    StreamEnded,
}

#[derive(Debug)]
struct Supervised {
    spec: ChildSpec,
    state: State,
    backoff: Backoff,
    restarts: u32,
}

/// The running services.
#[derive(Debug)]
pub struct Supervisor {
    children: Vec<Supervised>,
    ipc: IpcSettings,
    /// The stair events followed for [`ChildSpec::resumes`].
    events: Option<FrameSubscriber<StairEvent>>,
    /// The latest event's frame index, and when it was seen
    /// (CLOCK_MONOTONIC ns).
    latest_event: Option<(u64, u64)>,
}

fn spawn(spec: &ChildSpec, extra_args: &[String]) -> anyhow::Result<Child> {
    // Children's stdout (their exit summaries) goes to our stderr, so that
    // our stdout carries only the events.
    let stdout = std::io::stderr()
        .as_fd()
        .try_clone_to_owned()
        .context("cannot duplicate stderr")?;
    let mut command = Command::new(&spec.exe);
    command
        .args(&spec.args)
        .args(extra_args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(stdout))
        // Its own process group: Ctrl-C in a terminal reaches only the
        // supervisor, which then stops the children itself.
        .process_group(0);
    // SAFETY: the closure runs in the forked child before exec and only
    // calls prctl(2), which is async-signal-safe and touches no memory of
    // the parent.
    unsafe {
        command.pre_exec(|| {
            // If the supervisor dies (even by SIGKILL), the child gets
            // SIGTERM instead of running on orphaned.
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) == -1 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = command
        .spawn()
        .with_context(|| format!("cannot start {}", spec.exe.display()))?;
    tracing::info!(process = spec.name, pid = child.id(), "started");
    Ok(child)
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal}"),
        (None, None) => status.to_string(),
    }
}

impl Supervisor {
    /// A supervisor for the deployment `ipc` (whose dead nodes it cleans).
    pub fn new(ipc: IpcSettings) -> Self {
        Self {
            children: Vec::new(),
            ipc,
            events: None,
            latest_event: None,
        }
    }

    /// Follows the stair events through `ipc`'s node: a restarted child
    /// with [`ChildSpec::resumes`] continues after the latest one.
    pub fn follow_events(&mut self, ipc: &Ipc) -> anyhow::Result<()> {
        self.events = Some(ipc.subscriber::<StairEvent>()?);
        Ok(())
    }

    /// Takes the stair events that arrived (keeps the latest).
    fn take_events(&mut self) -> anyhow::Result<()> {
        let Some(events) = &mut self.events else {
            return Ok(());
        };
        while let Some(event) = events.receive()? {
            let frame = event.header.frame_index;
            if self.latest_event.is_none_or(|(latest, _)| frame > latest) {
                self.latest_event = Some((frame, monotonic_ns()));
            }
        }
        Ok(())
    }

    /// The arguments a restart of `spec` gets.
    fn restart_args(&self, spec: &ChildSpec) -> Vec<String> {
        match self.latest_event {
            Some((frame, seen_ns)) if spec.resumes => vec![
                "--resume-after-frame".into(),
                frame.to_string(),
                "--resume-seen-ns".into(),
                seen_ns.to_string(),
            ],
            _ => Vec::new(),
        }
    }

    /// Starts `spec` and watches it from now on.
    pub fn start(&mut self, spec: ChildSpec) -> anyhow::Result<()> {
        let child = spawn(&spec, &[])?;
        self.children.push(Supervised {
            spec,
            state: State::Running {
                child,
                since: Instant::now(),
            },
            backoff: Backoff::new(Duration::from_millis(100), Duration::from_secs(5)),
            restarts: 0,
        });
        Ok(())
    }

    /// Reaps exited children, cleans up after the dead, restarts those due.
    pub fn poll(&mut self) -> anyhow::Result<()> {
        self.take_events()?;
        let mut someone_died = false;
        let now = Instant::now();
        for supervised in &mut self.children {
            if let State::Running { child, since } = &mut supervised.state {
                let Some(status) = child.try_wait().context("waitpid failed")? else {
                    continue;
                };
                let ran = since.elapsed();
                if status.success() && supervised.spec.on_success == OnSuccess::Done {
                    tracing::info!(process = supervised.spec.name, "finished");
                    supervised.state = State::Done;
                    continue;
                }
                if status.code() == Some(i32::from(STREAM_ENDED_EXIT_CODE)) {
                    tracing::error!(
                        process = supervised.spec.name,
                        "its input ended on bad data (reported above); not restarted"
                    );
                    supervised.state = State::StreamEnded;
                    continue;
                }
                if ran >= STABLE_RUN {
                    supervised.backoff.reset();
                }
                let delay = supervised.backoff.next_delay();
                tracing::error!(
                    process = supervised.spec.name,
                    status = %describe(status),
                    ran_ms = ran.as_millis() as u64,
                    restart_in_ms = delay.as_millis() as u64,
                    "process died; restarting"
                );
                someone_died = true;
                supervised.state = State::Waiting {
                    restart_at: now + delay,
                };
            }
        }
        if someone_died {
            let removed = remove_dead_nodes(&self.ipc)?;
            tracing::info!(removed, "cleaned the iceoryx2 resources of dead nodes");
        }
        // Events published up to the death are in by now.
        self.take_events()?;
        for index in 0..self.children.len() {
            if let State::Waiting { restart_at } = self.children[index].state {
                if now >= restart_at {
                    let extra = self.restart_args(&self.children[index].spec);
                    let supervised = &mut self.children[index];
                    let child = spawn(&supervised.spec, &extra)?;
                    supervised.restarts += 1;
                    supervised.state = State::Running {
                        child,
                        since: Instant::now(),
                    };
                }
            }
        }
        Ok(())
    }

    /// Whether every child with [`OnSuccess::Done`] has finished (or ended
    /// its stream on bad input).
    pub fn finite_children_done(&self) -> bool {
        self.children
            .iter()
            .filter(|s| s.spec.on_success == OnSuccess::Done)
            .all(|s| matches!(s.state, State::Done | State::StreamEnded))
    }

    /// The children that ended their stream on bad input.
    pub fn ended_streams(&self) -> Vec<&'static str> {
        self.children
            .iter()
            .filter(|s| matches!(s.state, State::StreamEnded))
            .map(|s| s.spec.name)
            .collect()
    }

    /// Restarts so far, per child.
    pub fn restarts(&self) -> Vec<(&'static str, u32)> {
        self.children
            .iter()
            .map(|s| (s.spec.name, s.restarts))
            .collect()
    }

    /// Stops every child: SIGTERM in start order, a wait, SIGKILL for any
    /// that hang; reaps them all and cleans what the dead left.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        for supervised in &mut self.children {
            if let State::Running { child, .. } = &supervised.state {
                let pid = child.id() as libc::pid_t;
                // SAFETY: kill(2) on our own, not yet reaped child's pid.
                unsafe { libc::kill(pid, libc::SIGTERM) };
            }
        }
        let deadline = Instant::now() + STOP_TIMEOUT;
        for supervised in &mut self.children {
            let name = supervised.spec.name;
            if let State::Running { child, .. } = &mut supervised.state {
                loop {
                    if let Some(status) = child.try_wait().context("waitpid failed")? {
                        tracing::info!(process = name, status = %describe(status), "stopped");
                        break;
                    }
                    if Instant::now() >= deadline {
                        tracing::error!(process = name, "did not stop after SIGTERM; killing it");
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
            supervised.state = State::Done;
        }
        remove_dead_nodes(&self.ipc)?;
        Ok(())
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        // An error path left children running: never leave them behind.
        for supervised in &mut self.children {
            if let State::Running { child, .. } = &mut supervised.state {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}
