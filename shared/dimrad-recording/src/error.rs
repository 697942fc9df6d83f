//! Why a recording, or a file of it, could not be read.

use std::path::{Path, PathBuf};

/// Why a recording (or a file of it) could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// `meta.toml` is malformed or holds impossible values.
    #[error("{file}: {message}")]
    Meta {
        /// The file's name.
        file: String,
        /// What is wrong (with line and column where TOML says).
        message: String,
    },
    /// A line of `imu.csv` is malformed.
    #[error("{file}:{line}: {message}")]
    ImuCsv {
        /// The file's name.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// `worker_state.bin` is malformed.
    #[error("{file}: {message}")]
    WorkerState {
        /// The file's name.
        file: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A file the recording needs is absent.
    #[error("{}: {what}", dir.display())]
    Missing {
        /// The recording directory.
        dir: PathBuf,
        /// What is missing.
        what: String,
    },
}

impl RecordingError {
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
