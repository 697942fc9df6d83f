//! One instance per deployment: a second `dimrad run`, or a second copy of
//! a service, on the same iceoryx2 namespace and service prefix would
//! cross-connect with the first (both publishing frames and events on the
//! same services). Each takes an [`InstanceLock`] before it opens any
//! service, and a second one stops with the first one's process id.
//!
//! The lock is an advisory `flock` on a file beside iceoryx2's own service
//! files (its `root-path`, named after its global prefix and the service
//! prefix), so the kernel releases it when its holder dies, however it
//! dies: a process killed with `kill -9` leaves nothing to clean up.
//!
//! ```
//! use dimrad_ipc::instance::{InstanceLock, InstanceLockError};
//! use dimrad_ipc::{IpcOpenError, IpcSettings};
//!
//! let settings = IpcSettings::isolated("doc-instance");
//! let first = InstanceLock::acquire(&settings, "dimrad run")?;
//! let second = InstanceLock::acquire(&settings, "dimrad run");
//! assert!(matches!(
//!     second,
//!     Err(IpcOpenError::AlreadyRunning(InstanceLockError::Held { .. }))
//! ));
//! drop(first);
//! InstanceLock::acquire(&settings, "dimrad run")?;
//! # Ok::<(), IpcOpenError>(())
//! ```

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::path::PathBuf;

use crate::config::{load_config, IpcSettings};
pub use crate::error::InstanceLockError;
use crate::error::IpcOpenError;

/// Held while this process is the one instance of its role in its
/// deployment; released when dropped or when the process ends.
#[derive(Debug)]
pub struct InstanceLock {
    _file: File,
}

impl InstanceLock {
    /// The lock file of `role` in the deployment of `settings`.
    pub fn path(settings: &IpcSettings, role: &str) -> Result<PathBuf, IpcOpenError> {
        let config = load_config(&settings.iceoryx2_config)?;
        let dir = PathBuf::from(config.global.root_path().to_string());
        Ok(dir.join(format!(
            "{}{}.{role}.lock",
            config.global.prefix, settings.service_prefix
        )))
    }

    /// Takes the lock of `role` (e.g. `dimrad run`, `dimrad-dsp-worker`)
    /// in the deployment of `settings`, without waiting: held by another
    /// live process, it fails with [`InstanceLockError::Held`].
    pub fn acquire(settings: &IpcSettings, role: &str) -> Result<Self, IpcOpenError> {
        let path = Self::path(settings, &role.replace(' ', "-"))?;
        Ok(Self::acquire_file(path, role, &settings.service_prefix)?)
    }

    fn acquire_file(path: PathBuf, role: &str, prefix: &str) -> Result<Self, InstanceLockError> {
        let io = |source| InstanceLockError::Io {
            path: path.clone(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        // SAFETY: a valid open descriptor for the duration of the call.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let error = std::io::Error::last_os_error();
            if error.kind() != std::io::ErrorKind::WouldBlock {
                return Err(io(error));
            }
            let mut text = String::new();
            let holder = file
                .read_to_string(&mut text)
                .ok()
                .and_then(|_| text.trim().parse().ok());
            return Err(InstanceLockError::Held {
                role: role.to_owned(),
                prefix: prefix.to_owned(),
                holder,
                path,
            });
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        Ok(Self { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_instance_is_refused_with_the_first_ones_process_id() {
        let settings = IpcSettings::isolated("t-instance");
        let _first = InstanceLock::acquire(&settings, "dimrad-dsp-worker").unwrap();
        let error = InstanceLock::acquire(&settings, "dimrad-dsp-worker").unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains("dimrad-dsp-worker is already running")
                && message.contains(&settings.service_prefix)
                && message.contains(&format!("process {}", std::process::id())),
            "{message}"
        );
        // Other roles and other prefixes are other instances.
        InstanceLock::acquire(&settings, "dimrad-radar-reader").unwrap();
        InstanceLock::acquire(&IpcSettings::isolated("t-instance"), "dimrad-dsp-worker").unwrap();
    }
}
