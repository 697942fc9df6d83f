//! Simulated sensors behind the real operating-system interfaces, so that
//! the readers are tested through their real serial and network code:
//!
//! - [`pty::PtyDevice`]: a pseudo-terminal pair whose slave appears at a
//!   fixed path (a symlink, like `/dev/ttyACM0`), and can be unplugged and
//!   plugged back in;
//! - [`iwr1642::Iwr1642Emulator`]: the mmWave demo's CLI port (prompt,
//!   `Done`, `Error`) and data port (TLV frames paced as 921600 baud would),
//!   streaming caller-made frames or, with [`iwr1642_sim`], point clouds
//!   computed from the simulator through the DSP chain;
//! - [`wt901::Wt901Emulator`]: a WitMotion WT901 streaming its packets;
//! - [`dca1000::Dca1000Emulator`]: raw-mode UDP on loopback with optional
//!   loss and reordering;
//! - [`harness`]: a service binary run as a test's child process.
//!
//! No root is needed: pseudo-terminals and loopback sockets are open to
//! every user.

pub mod dca1000;
pub mod harness;
pub mod iwr1642;
pub mod iwr1642_sim;
pub mod pty;
pub mod wt901;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A background thread that stops when its handle is dropped.
#[derive(Debug)]
struct Worker {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    fn spawn(name: &str, body: impl FnOnce(Arc<AtomicBool>) + Send + 'static) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || body(flag))
            .expect("spawning an emulator thread");
        Self {
            stop,
            thread: Some(thread),
        }
    }

    fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop();
    }
}
