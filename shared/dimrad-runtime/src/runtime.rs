//! What every DimRad service process shares besides its ports: its `main`
//! ([`run_service`]: logging set up, errors reported, exit code), a shutdown
//! flag raised by SIGINT/SIGTERM, the backoff between reconnects, the wait
//! for a serial device's bytes, and the pacer of the sources that publish on
//! their own schedule (replays and the simulator).
//!
//! ```
//! use core::time::Duration;
//! use dimrad_runtime::runtime::Backoff;
//!
//! let mut backoff = Backoff::new(Duration::from_millis(100), Duration::from_millis(350));
//! assert_eq!(backoff.next_delay(), Duration::from_millis(100));
//! assert_eq!(backoff.next_delay(), Duration::from_millis(200));
//! assert_eq!(backoff.next_delay(), Duration::from_millis(350));
//! backoff.reset();
//! assert_eq!(backoff.next_delay(), Duration::from_millis(100));
//! ```

use core::time::Duration;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use thiserror::Error;

use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns};

/// Why [`Shutdown::install`] failed.
#[derive(Debug, Error)]
#[error("the SIGINT/SIGTERM handlers could not be installed: {0}")]
pub struct ShutdownInstallError(#[from] std::io::Error);

/// A flag raised by SIGINT or SIGTERM (or by [`Shutdown::request`]); the
/// per-frame loops poll it between bounded waits.
#[derive(Debug, Clone)]
pub struct Shutdown {
    requested: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs handlers for SIGINT and SIGTERM that raise the flag.
    pub fn install() -> Result<Self, ShutdownInstallError> {
        let shutdown = Self::new();
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(signal, Arc::clone(&shutdown.requested))?;
        }
        Ok(shutdown)
    }

    /// A flag without signal handlers (for in-process use and tests).
    pub fn new() -> Self {
        Self {
            requested: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Whether shutdown was requested.
    pub fn is_requested(&self) -> bool {
        self.requested.load(Ordering::Relaxed)
    }

    /// Requests shutdown.
    pub fn request(&self) {
        self.requested.store(true, Ordering::Relaxed);
    }

    /// Sleeps for `duration` in short steps; false if shutdown was requested
    /// meanwhile (the caller stops instead of retrying).
    pub fn sleep(&self, duration: Duration) -> bool {
        const STEP: Duration = Duration::from_millis(20);
        let deadline = Instant::now() + duration;
        loop {
            if self.is_requested() {
                return false;
            }
            let now = Instant::now();
            if now >= deadline {
                return true;
            }
            std::thread::sleep(STEP.min(deadline - now));
        }
    }
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::new()
    }
}

/// Exponential backoff between reconnection attempts: doubles from
/// `initial` up to `max`, back to `initial` after a success.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    initial: Duration,
    max: Duration,
    next: Duration,
}

impl Backoff {
    /// A backoff starting at `initial` and never exceeding `max`.
    pub fn new(initial: Duration, max: Duration) -> Self {
        Self {
            initial,
            max: max.max(initial),
            next: initial,
        }
    }

    /// The delay before the next attempt; doubles the one after.
    pub fn next_delay(&mut self) -> Duration {
        let delay = self.next;
        self.next = (self.next * 2).min(self.max);
        delay
    }

    /// Starts over after a successful connection.
    pub fn reset(&mut self) {
        self.next = self.initial;
    }
}

/// Holds a replayed or simulated stream to its own clock: the item at
/// stream time `t_s` is due when CLOCK_MONOTONIC reads `anchor_ns + t_s`.
///
/// A replay anchors at its start (t = 0 is now); the live simulator anchors
/// at its clock origin, so that every reader given the same origin publishes
/// item t at the same moment and its `t_ns` is the moment it became due.
/// Items already due are not waited for (a late start catches up).
///
/// ```
/// use dimrad_runtime::runtime::{Pacer, Shutdown};
/// use dimrad_ipc::trace::monotonic_ns;
///
/// let shutdown = Shutdown::new();
/// let pacer = Pacer::new(monotonic_ns(), true);
/// let start = std::time::Instant::now();
/// assert!(pacer.wait_until(0.01, &shutdown));
/// assert!(start.elapsed() >= std::time::Duration::from_millis(9));
/// assert!(Pacer::new(0, false).wait_until(1e6, &shutdown)); // unpaced: at once
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pacer {
    anchor_ns: u64,
    pace: bool,
    speed: f64,
}

impl Pacer {
    /// A pacer whose stream time 0 is CLOCK_MONOTONIC `anchor_ns`; with
    /// `pace` false it never waits (as fast as possible).
    pub fn new(anchor_ns: u64, pace: bool) -> Self {
        Self {
            anchor_ns,
            pace,
            speed: 1.0,
        }
    }

    /// The same pacer running `speed` times as fast (stream time `t_s` is
    /// due at the anchor plus `t_s / speed`); `speed` must be positive.
    pub fn at_speed(self, speed: f64) -> Self {
        Self { speed, ..self }
    }

    /// Waits until stream time `t_s` is due; false if shutdown was requested
    /// (before or while waiting). Allocation-free.
    pub fn wait_until(&self, t_s: f64, shutdown: &Shutdown) -> bool {
        if self.pace {
            let due_ns = sensor_time_ns(self.anchor_ns, t_s / self.speed);
            let now_ns = monotonic_ns();
            if now_ns < due_ns {
                return shutdown.sleep(Duration::from_nanos(due_ns - now_ns));
            }
        }
        !shutdown.is_requested()
    }
}

/// Exit code of a service that stopped with an error.
pub const SERVICE_FAILURE_EXIT_CODE: u8 = 2;

/// Exit code of a replaying service whose input ended on bad data (a
/// damaged `imu.csv`): it reported the error once and ended its stream.
/// Not a crash: the supervisor leaves it stopped instead of restarting it
/// (a restart would meet the same bad data again).
pub const STREAM_ENDED_EXIT_CODE: u8 = 3;

/// How a service's work ended, for [`run_service_until`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceEnd {
    /// Shut down, or its input is done: exit code 0.
    Finished,
    /// Its input ended on bad data, already reported:
    /// [`STREAM_ENDED_EXIT_CODE`].
    StreamEnded,
}

/// The `main` of a service process: logs to stderr with the level from
/// `RUST_LOG` (default `info`), runs `service`, and turns an error into a
/// logged message (with its causes) and exit code
/// [`SERVICE_FAILURE_EXIT_CODE`].
pub fn run_service<E: std::fmt::Display>(
    service: impl FnOnce() -> Result<(), E>,
) -> std::process::ExitCode {
    run_service_until(|| service().map(|()| ServiceEnd::Finished))
}

/// [`run_service`] for a service that may end its stream on bad input
/// ([`ServiceEnd::StreamEnded`]: exit code [`STREAM_ENDED_EXIT_CODE`]).
pub fn run_service_until<E: std::fmt::Display>(
    service: impl FnOnce() -> Result<ServiceEnd, E>,
) -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    match service() {
        Ok(ServiceEnd::Finished) => std::process::ExitCode::SUCCESS,
        Ok(ServiceEnd::StreamEnded) => std::process::ExitCode::from(STREAM_ENDED_EXIT_CODE),
        Err(error) => {
            tracing::error!("{error:#}");
            std::process::ExitCode::from(SERVICE_FAILURE_EXIT_CODE)
        }
    }
}

/// Waits until `device` has bytes to read (true) or `timeout` passes
/// (false); a hang-up (the device was unplugged) is an error. Allocation-free
/// (a serial port's own read timeout allocates an error value).
pub fn wait_readable(
    device: &impl std::os::fd::AsRawFd,
    timeout: Duration,
) -> std::io::Result<bool> {
    let mut fd = libc::pollfd {
        fd: device.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let millis = libc::c_int::try_from(timeout.as_millis()).unwrap_or(libc::c_int::MAX);
    // SAFETY: one valid pollfd for the duration of the call.
    let ready = unsafe { libc::poll(&mut fd, 1, millis) };
    if ready < 0 {
        let error = std::io::Error::last_os_error();
        return if error.kind() == std::io::ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(error)
        };
    }
    if fd.revents & libc::POLLIN != 0 {
        return Ok(true);
    }
    if fd.revents & (libc::POLLHUP | libc::POLLERR | libc::POLLNVAL) != 0 {
        return Err(std::io::ErrorKind::BrokenPipe.into());
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_requested_shutdown_cuts_a_sleep_short() {
        let shutdown = Shutdown::new();
        assert!(shutdown.sleep(Duration::from_millis(1)));
        shutdown.request();
        let start = Instant::now();
        assert!(!shutdown.sleep(Duration::from_secs(10)));
        assert!(start.elapsed() < Duration::from_secs(1));
    }

    #[test]
    fn a_faster_pacer_makes_stream_times_due_sooner() {
        let shutdown = Shutdown::new();
        let pacer = Pacer::new(monotonic_ns(), true).at_speed(100.0);
        let start = Instant::now();
        assert!(pacer.wait_until(1.0, &shutdown));
        let waited = start.elapsed();
        assert!(waited >= Duration::from_millis(9) && waited < Duration::from_millis(500));
    }
}
