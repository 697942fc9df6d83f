//! Running a DimRad service process in a test: start the real binary with
//! a unique iceoryx2 prefix, subscribe through dimrad-ipc, stop it with
//! SIGTERM, and never leave it behind (killed on drop).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use dimrad_ipc::payload::Payload;
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::{Ipc, IpcSettings};

/// A path in the repository.
pub fn repo_path(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

/// IPC settings with a prefix no other test or run uses.
pub fn unique_ipc(test: &str) -> IpcSettings {
    IpcSettings::isolated(&format!("t-{test}"))
}

/// CAP_SYS_NICE's number (linux/capability.h).
pub const CAP_SYS_NICE: libc::c_ulong = 23;
/// CAP_IPC_LOCK's number (linux/capability.h).
pub const CAP_IPC_LOCK: libc::c_ulong = 14;
/// RLIMIT_MEMLOCK of [`ServiceProcess::start_unprivileged`] (a common
/// distribution default), bytes.
pub const UNPRIVILEGED_MEMLOCK_BYTES: libc::rlim_t = 64 * 1024;

/// A service process; killed on drop if the test did not stop it.
#[derive(Debug)]
pub struct ServiceProcess {
    child: Option<Child>,
}

impl ServiceProcess {
    /// Starts the binary `exe` with `args`, the test's IPC settings and no
    /// `--config` (a test runs in its crate's folder, which has no
    /// config/dimrad.toml: the built-in settings).
    pub fn start(exe: &str, ipc: &IpcSettings, args: &[&str]) -> Self {
        let child = Self::command(exe, None, ipc, args)
            .spawn()
            .expect("starting the service");
        Self { child: Some(child) }
    }

    /// Starts the binary `exe` with the settings file `config` (a
    /// `dimrad.toml`, e.g. one `[sim]` for several readers), `args` and the
    /// test's IPC settings.
    pub fn start_with_config(exe: &str, config: &Path, ipc: &IpcSettings, args: &[&str]) -> Self {
        let child = Self::command(exe, Some(config), ipc, args)
            .spawn()
            .expect("starting the service");
        Self { child: Some(child) }
    }

    /// As [`ServiceProcess::start_with_config`], but the process runs
    /// without the privileges of real-time set-ups, whoever runs the test:
    /// CAP_SYS_NICE and CAP_IPC_LOCK are dropped from its capability
    /// bounding set before it executes (so even root's program starts
    /// without them), RLIMIT_RTPRIO is 0 and RLIMIT_MEMLOCK 64 KiB.
    pub fn start_unprivileged(exe: &str, config: &Path, ipc: &IpcSettings, args: &[&str]) -> Self {
        use std::os::unix::process::CommandExt;
        let mut command = Self::command(exe, Some(config), ipc, args);
        // SAFETY: the closure runs in the forked child before exec and
        // only makes system calls (prctl, setrlimit), which are
        // async-signal-safe; it touches no memory of the parent.
        unsafe {
            command.pre_exec(|| {
                for cap in [CAP_SYS_NICE, CAP_IPC_LOCK] {
                    // Fails with EPERM without CAP_SETPCAP: then the test
                    // runs unprivileged and the process lacks both anyway.
                    libc::prctl(libc::PR_CAPBSET_DROP, cap, 0, 0, 0);
                }
                for (resource, limit) in [
                    (libc::RLIMIT_RTPRIO, 0),
                    (libc::RLIMIT_MEMLOCK, UNPRIVILEGED_MEMLOCK_BYTES),
                ] {
                    let limit = libc::rlimit {
                        rlim_cur: limit,
                        rlim_max: limit,
                    };
                    if libc::setrlimit(resource, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        let child = command.spawn().expect("starting the service");
        Self { child: Some(child) }
    }

    fn command(exe: &str, config: Option<&Path>, ipc: &IpcSettings, args: &[&str]) -> Command {
        let mut command = Command::new(exe);
        if let Some(config) = config {
            command.arg("--config").arg(config);
        }
        command
            .arg("--iceoryx2-config")
            .arg(&ipc.iceoryx2_config)
            .arg("--ipc-prefix")
            .arg(&ipc.service_prefix)
            .args(args)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        command
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Waits up to `timeout` for the process to exit by itself.
    pub fn wait_exit(&mut self, timeout: Duration) -> Finished {
        let deadline = Instant::now() + timeout;
        let child = self.child.as_mut().expect("running");
        loop {
            if child.try_wait().expect("waiting").is_some() {
                let output = self
                    .child
                    .take()
                    .expect("running")
                    .wait_with_output()
                    .expect("output");
                return Finished {
                    code: output.status.code(),
                    stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
                    stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
                };
            }
            assert!(
                Instant::now() < deadline,
                "the service did not exit within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Sends SIGTERM and waits for a clean exit.
    pub fn terminate(mut self) -> Finished {
        let pid = self.child.as_ref().expect("running").id() as libc::pid_t;
        // SAFETY: kill(2) on our own child's pid; no memory is involved.
        unsafe { libc::kill(pid, libc::SIGTERM) };
        self.wait_exit(Duration::from_secs(5))
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|child| child.try_wait().expect("waiting").is_none())
    }
}

impl Drop for ServiceProcess {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// How the reader ended.
#[derive(Debug)]
pub struct Finished {
    /// Exit code.
    pub code: Option<i32>,
    /// Standard output (the summary line).
    pub stdout: String,
    /// Standard error (the log).
    pub stderr: String,
}

impl Finished {
    /// The summary line as JSON.
    pub fn summary(&self) -> serde_json::Value {
        let line = self
            .stdout
            .lines()
            .last()
            .unwrap_or_else(|| panic!("no summary line; stderr:\n{}", self.stderr));
        serde_json::from_str(line).unwrap_or_else(|e| panic!("summary is not JSON ({e}): {line}"))
    }
}

/// Runs `exe` with `args`, which must refuse to start: it exits within
/// 20 s, not with 0, and its log contains `message`.
pub fn assert_refused_at_start(exe: &str, ipc: &IpcSettings, args: &[&str], message: &str) {
    let finished = ServiceProcess::start(exe, ipc, args).wait_exit(Duration::from_secs(20));
    assert_ne!(finished.code, Some(0), "{}", finished.stderr);
    assert!(finished.stderr.contains(message), "{}", finished.stderr);
}

/// Receives until `count` frames arrived or `timeout` passed; hands each
/// frame to `check`.
pub fn receive<T: Payload>(
    subscriber: &mut FrameSubscriber<T>,
    count: usize,
    timeout: Duration,
    mut check: impl FnMut(&T),
) -> usize {
    let deadline = Instant::now() + timeout;
    let mut received = 0;
    while received < count && Instant::now() < deadline {
        let _ = subscriber.wait(Duration::from_millis(50)).expect("waiting");
        while let Some(frame) = subscriber.receive().expect("receiving") {
            check(&frame);
            received += 1;
        }
    }
    received
}

/// The test's own node.
pub fn subscribe<T: Payload>(ipc: &IpcSettings) -> (Ipc, FrameSubscriber<T>) {
    let node = Ipc::open(ipc, "reader-test").expect("test node");
    let subscriber = node.subscriber::<T>().expect("subscriber");
    (node, subscriber)
}
