//! Helpers of the reader's integration tests: start the real binary against
//! a simulated device, subscribe through dimrad-ipc, stop it with SIGTERM.

#![allow(dead_code)] // each test file uses its own part of the helpers

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use dimrad_core::dca1000::{encode_frame, RawCube, RawFrameLayout};
use dimrad_core::radar_config::RadarConfig;
use dimrad_ipc::payload::Payload;
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::{Ipc, IpcSettings};
use num_complex::Complex;

/// A path in the repository.
pub fn repo_path(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

/// IPC settings with a prefix no other test or run uses.
pub fn unique_ipc(test: &str) -> IpcSettings {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    IpcSettings {
        iceoryx2_config: repo_path("config/iceoryx2.toml"),
        service_prefix: format!(
            "t-{test}-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ),
    }
}

/// The reader process; killed on drop if the test did not stop it.
pub struct Reader {
    child: Option<Child>,
}

impl Reader {
    /// Starts `dimrad-radar-reader` with `args` and the test's IPC settings.
    pub fn start(ipc: &IpcSettings, args: &[&str]) -> Self {
        let child = Command::new(env!("CARGO_BIN_EXE_dimrad-radar-reader"))
            .arg("--config")
            .arg("/nonexistent/dimrad.toml")
            .arg("--iceoryx2-config")
            .arg(&ipc.iceoryx2_config)
            .arg("--ipc-prefix")
            .arg(&ipc.service_prefix)
            .args(args)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting the reader");
        Self { child: Some(child) }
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
                "the reader did not exit within {timeout:?}"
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

impl Drop for Reader {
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

/// The raw frame layout of the shipped profile.
pub fn shipped_layout() -> RawFrameLayout {
    let path = repo_path("config/iwr1642_dimrad.cfg");
    let text = std::fs::read_to_string(&path).unwrap();
    RadarConfig::parse(&text, "cfg")
        .unwrap()
        .raw_frame_layout()
        .unwrap()
}

/// A cube whose every sample identifies frame, position and part.
pub fn test_cube(layout: RawFrameLayout, frame: usize) -> RawCube {
    let mut cube = RawCube::new(layout);
    for (i, sample) in cube.as_mut_slice().iter_mut().enumerate() {
        *sample = Complex::new(
            (i as i16).wrapping_mul(3),
            (frame as i16) * 100 - (i % 97) as i16,
        );
    }
    cube
}

/// `frames` test cubes back to back, `adc_data.bin` format.
pub fn stream_of(layout: RawFrameLayout, frames: usize) -> Vec<u8> {
    let mut stream = vec![0u8; layout.frame_bytes() * frames];
    for (frame, bytes) in stream.chunks_exact_mut(layout.frame_bytes()).enumerate() {
        encode_frame(&test_cube(layout, frame), bytes).unwrap();
    }
    stream
}
