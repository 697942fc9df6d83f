//! End-to-end tests of DimRad (in this crate's `tests/` folder) and the few
//! helpers they share: running the `dimrad` command line in-process and
//! reading its JSON Lines output.

use std::path::{Path, PathBuf};

/// What one `dimrad` invocation produced.
#[derive(Debug)]
pub struct CliOutput {
    /// The exit code.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl CliOutput {
    /// Standard output parsed as JSON Lines (panics with the offending line
    /// if one is not JSON).
    pub fn json_lines(&self) -> Vec<serde_json::Value> {
        self.stdout
            .lines()
            .map(|line| {
                serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
            })
            .collect()
    }
}

/// Runs `dimrad ARGS...` through the same entry point as the binary.
pub fn dimrad(args: &[&str]) -> CliOutput {
    let mut stdout = Vec::new();
    let mut stderr = Vec::new();
    let argv = std::iter::once("dimrad").chain(args.iter().copied());
    let code = dimrad::run(argv, &mut stdout, &mut stderr);
    CliOutput {
        code,
        stdout: String::from_utf8(stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(stderr).expect("stderr is UTF-8"),
    }
}

/// Writes a simulated approach of `frames` frames (simulation seed `seed`)
/// into `dir` with `dimrad sim recording`; returns `dir` for command lines.
pub fn sim_recording(dir: &Path, frames: u32, seed: u64) -> String {
    let out = dir.display().to_string();
    let sim = dimrad(&[
        "sim",
        "recording",
        "--out",
        &out,
        "--frames",
        &frames.to_string(),
        "--seed",
        &seed.to_string(),
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    out
}

/// The repository's top folder (for shipped configs and fixtures).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the repository")
        .to_path_buf()
}

/// A path in the repository, as a string for command lines.
pub fn repo_path(relative: &str) -> String {
    repo_root().join(relative).display().to_string()
}

/// A service binary of the workspace, next to the test's own target
/// directory (`cargo test --workspace` builds every binary first).
pub fn workspace_binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("the test sits in target/<profile>/deps");
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing: build the workspace's binaries first (`cargo build --workspace`)",
        path.display()
    );
    path
}

/// A service prefix no other test or run uses.
pub fn unique_prefix(test: &str) -> String {
    dimrad_ipc::unique_service_prefix(&format!("t-{test}"))
}

/// The IPC settings of a test run with `prefix` (the shipped iceoryx2
/// configuration, by absolute path).
pub fn test_ipc(prefix: &str) -> dimrad_ipc::IpcSettings {
    dimrad_ipc::IpcSettings {
        iceoryx2_config: repo_root().join("config/iceoryx2.toml"),
        service_prefix: prefix.to_owned(),
        transport: dimrad_ipc::Transport::SharedMemory,
    }
}

/// The per-frame keys `dimrad replay --json` shares with the live events
/// of `dimrad run --json` (what live = replay = offline compares).
pub const OFFLINE_KEYS: [&str; 16] = [
    "frame",
    "t_s",
    "gamma_deg",
    "radar_height_cm",
    "initial",
    "enhanced",
    "fused",
    "staircase",
    "staircase_distance_m",
    "staircase_risers",
    "distance_to_riser_m",
    "track_status",
    "track_frames",
    "depth_sigma_cm",
    "height_sigma_cm",
    "distance_sigma_m",
];

/// The summary line a service printed at exit (on the run's stderr): the
/// last line that is a JSON object starting with `first_key`.
pub fn summary(log: &str, first_key: &str) -> serde_json::Value {
    let line = log
        .lines()
        .rev()
        .find(|line| line.starts_with(&format!("{{\"{first_key}\"")))
        .unwrap_or_else(|| panic!("no summary starting with {first_key}:\n{log}"));
    serde_json::from_str(line).expect("summary JSON")
}

/// Fails if any service of `prefix` is left.
pub fn assert_nothing_left(prefix: &str) {
    let left = dimrad_ipc::housekeeping::services_of(&test_ipc(prefix)).expect("listing services");
    assert!(left.is_empty(), "services left after the run: {left:?}");
}

/// A `dimrad` process (`run`, `record`, ...) whose output lines are collected as they come;
/// stopped with SIGTERM (and killed if it hangs) when dropped.
#[derive(Debug)]
pub struct SystemRun {
    child: Option<std::process::Child>,
    stdout: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    stderr: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    readers: Vec<std::thread::JoinHandle<()>>,
}

fn collect(
    stream: impl std::io::Read + Send + 'static,
) -> (
    std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    std::thread::JoinHandle<()>,
) {
    use std::io::BufRead;
    let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = std::sync::Arc::clone(&lines);
    let handle = std::thread::spawn(move || {
        for line in std::io::BufReader::new(stream)
            .lines()
            .map_while(Result::ok)
        {
            sink.lock().expect("lines").push(line);
        }
    });
    (lines, handle)
}

impl SystemRun {
    /// Starts `dimrad run ARGS` with the shipped settings and the test's
    /// service prefix, from the repository's top folder.
    pub fn start(prefix: &str, args: &[&str]) -> Self {
        Self::spawn("run", "config/dimrad.toml", prefix, args)
    }

    /// Starts `dimrad SUBCOMMAND ARGS` (`run`, `record`, `monitor`) with the
    /// settings file `config` and the test's service prefix, from the
    /// repository's top folder.
    pub fn spawn(subcommand: &str, config: &str, prefix: &str, args: &[&str]) -> Self {
        Self::spawn_with_ipc(subcommand, config, &test_ipc(prefix), args)
    }

    /// [`SystemRun::spawn`] with other IPC settings than [`test_ipc`]'s
    /// (e.g. an iceoryx2 configuration of its own, or another transport).
    pub fn spawn_with_ipc(
        subcommand: &str,
        config: &str,
        ipc: &dimrad_ipc::IpcSettings,
        args: &[&str],
    ) -> Self {
        use std::process::{Command, Stdio};
        let prefix = ipc.service_prefix.as_str();
        let mut child = Command::new(workspace_binary("dimrad"))
            .current_dir(repo_root())
            .arg(subcommand)
            .args(["--config", config, "--ipc-prefix", prefix])
            .arg("--iceoryx2-config")
            .arg(&ipc.iceoryx2_config)
            .args(["--ipc-transport", ipc.transport.name()])
            .args(args)
            .env("RUST_LOG", "info")
            .env_remove("CARGO")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting dimrad run");
        let (stdout, out_reader) = collect(child.stdout.take().expect("stdout"));
        let (stderr, err_reader) = collect(child.stderr.take().expect("stderr"));
        Self {
            child: Some(child),
            stdout,
            stderr,
            readers: vec![out_reader, err_reader],
        }
    }

    /// The process id of `dimrad run`.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Standard output so far, parsed as JSON Lines.
    pub fn events(&self) -> Vec<serde_json::Value> {
        self.stdout
            .lock()
            .expect("lines")
            .iter()
            .map(|line| serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}")))
            .collect()
    }

    /// Standard error so far (logs, the services' summary lines).
    pub fn log(&self) -> String {
        self.stderr.lock().expect("lines").join("\n")
    }

    /// Waits up to `timeout` for `done(self)` to hold.
    pub fn wait_for(
        &self,
        timeout: std::time::Duration,
        mut done: impl FnMut(&Self) -> bool,
    ) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        while std::time::Instant::now() < deadline {
            if done(self) {
                return true;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        done(self)
    }

    /// Sends SIGTERM (what Ctrl-C or systemd sends) and waits for the run
    /// to stop; returns its exit code.
    pub fn terminate(&mut self) -> Option<i32> {
        // SAFETY: kill(2) on our own, not yet reaped child.
        unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGTERM) };
        self.wait_exit(std::time::Duration::from_secs(20))
    }

    /// Waits up to `timeout` for the run to end by itself (a replay ends);
    /// returns its exit code.
    pub fn wait_exit(&mut self, timeout: std::time::Duration) -> Option<i32> {
        let deadline = std::time::Instant::now() + timeout;
        let log = std::sync::Arc::clone(&self.stderr);
        let child = self.child.as_mut().expect("running");
        let status = loop {
            if let Some(status) = child.try_wait().expect("waitpid") {
                break status;
            }
            if std::time::Instant::now() >= deadline {
                let log = log.lock().expect("lines").join("\n");
                panic!("the dimrad process did not end within {timeout:?}:\n{log}");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        self.child = None;
        for reader in self.readers.drain(..) {
            let _ = reader.join();
        }
        status.code()
    }
}

impl Drop for SystemRun {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            // SAFETY: kill(2) on our own, not yet reaped child.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
            while std::time::Instant::now() < deadline {
                if let Ok(Some(_)) = child.try_wait() {
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The children of process `parent` whose command name is `comm` (as
/// `/proc/PID/comm` shows it: at most 15 characters).
pub fn child_pids(parent: u32, comm: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(Result::ok)
        .filter_map(|entry| entry.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                return false;
            };
            // pid (comm) state ppid ...
            let Some(close) = stat.rfind(')') else {
                return false;
            };
            let name = stat[..close].split_once('(').map(|(_, name)| name);
            let ppid = stat[close + 1..].split_whitespace().nth(1);
            name == Some(comm) && ppid == Some(&parent.to_string())
        })
        .collect()
}

/// A bridge set up for one test: a copy of the shipped settings whose
/// `[bridge]` names a leg of its own and a zenoh configuration that listens
/// on a free loopback port, without scouting, so that tests running in
/// parallel never meet and no packet leaves the machine. The leg's services
/// run at SCHED_FIFO 50 as on the SoM (`[realtime] fifo_priority`), the
/// bridge and the remote subscribers at normal priority: what the tests
/// show is that those never delay the leg.
#[derive(Debug, Clone)]
pub struct BridgeSetup {
    /// The settings file, for `--config`.
    pub config: String,
    /// Where the bridge listens: `tcp/127.0.0.1:<port>`.
    pub endpoint: String,
    /// The leg id in its keys.
    pub leg_id: String,
}

/// Writes the settings and the zenoh configuration of a bridge with
/// `encoding` (`raw` or `json`) into `dir`.
pub fn bridge_setup(dir: &Path, test: &str, encoding: &str) -> BridgeSetup {
    // A port the kernel just gave out and took back: free for the bridge.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|listener| listener.local_addr())
        .expect("a free loopback port")
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let zenoh = dir.join("zenoh-bridge.json5");
    std::fs::write(
        &zenoh,
        format!(
            "{{ mode: \"peer\", listen: {{ endpoints: [\"{endpoint}\"] }}, \
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}\n"
        ),
    )
    .expect("writing the zenoh configuration");
    let leg_id = format!("{test}-{}", std::process::id());
    let shipped = std::fs::read_to_string(repo_root().join("config/dimrad.toml"))
        .expect("the shipped settings");
    let replaced = shipped
        .replace("leg_id = \"leg\"", &format!("leg_id = \"{leg_id}\""))
        .replace(
            "zenoh_config = \"config/zenoh-bridge.json5\"",
            &format!("zenoh_config = \"{}\"", zenoh.display()),
        )
        .replace("encoding = \"raw\"", &format!("encoding = \"{encoding}\""))
        .replace("fifo_priority = 0", "fifo_priority = 50");
    assert!(
        replaced.contains(&leg_id)
            && replaced.contains(&zenoh.display().to_string())
            && replaced.contains("fifo_priority = 50"),
        "the shipped settings' [bridge] or [realtime] section changed: update bridge_setup"
    );
    let config = dir.join("dimrad.toml");
    std::fs::write(&config, replaced).expect("writing the settings");
    BridgeSetup {
        config: config.display().to_string(),
        endpoint,
        leg_id,
    }
}
