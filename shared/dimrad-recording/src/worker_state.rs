//! `worker_state.bin`: where the running system was at a recording's first
//! frame, written by `dimrad record`, so that a recording begun in the
//! middle of a run replays to the events the live system gave
//! (docs/recording.md, docs/conventions.md).
//!
//! Layout, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `DIMRADWS` |
//! | 4 | format version (1) |
//! | 8 | `first_frame_index`: the live system's index of the recording's frame 0 |
//! | 8 | `first_frame_offset_ns`: frame 0's time on the live chain's clock, ns |
//! | 4 | n, the length of the chain state |
//! | n | the chain state (`dimrad_pipeline::state`, postcard) |
//!
//! ```
//! use dimrad_recording::worker_state::WorkerStateFile;
//!
//! let saved = WorkerStateFile {
//!     first_frame_index: 40,
//!     first_frame_offset_ns: 4_000_000_000,
//!     chain_state: vec![1, 2, 3],
//! };
//! let bytes = saved.to_bytes();
//! assert_eq!(WorkerStateFile::from_bytes(&bytes, "worker_state.bin")?, saved);
//! # Ok::<(), dimrad_recording::RecordingError>(())
//! ```

use std::io::Write;
use std::path::Path;

use crate::error::RecordingError;

/// File name of the worker's state at the first frame.
pub const WORKER_STATE_FILE: &str = "worker_state.bin";

const MAGIC: &[u8; 8] = b"DIMRADWS";
const FORMAT_VERSION: u32 = 1;
/// Magic, version, index, offset and length.
const HEADER_BYTES: usize = 8 + 4 + 8 + 8 + 4;

/// The content of `worker_state.bin`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkerStateFile {
    /// The live system's index of the recording's frame 0: a replay
    /// numbers the frames from it, as the live events did.
    pub first_frame_index: u64,
    /// Frame 0's acquisition time on the live chain's clock (ns since the
    /// running system's clock origin): a replay times the frames from it.
    pub first_frame_offset_ns: u64,
    /// The chain's state before frame 0 was dimensioned, with every IMU
    /// sample up to frame 0's time taken (`dimrad_pipeline::state`).
    pub chain_state: Vec<u8>,
}

impl WorkerStateFile {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(HEADER_BYTES + self.chain_state.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&self.first_frame_index.to_le_bytes());
        bytes.extend_from_slice(&self.first_frame_offset_ns.to_le_bytes());
        let length = u32::try_from(self.chain_state.len()).expect("a chain state below 4 GiB");
        bytes.extend_from_slice(&length.to_le_bytes());
        bytes.extend_from_slice(&self.chain_state);
        bytes
    }

    /// Parses the file's bytes; `source` names the file in errors.
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<Self, RecordingError> {
        let invalid = |message: String| RecordingError::WorkerState {
            file: source.to_owned(),
            message,
        };
        if bytes.len() < HEADER_BYTES {
            return Err(invalid(format!(
                "{} bytes: expected a header of {HEADER_BYTES} bytes",
                bytes.len()
            )));
        }
        if &bytes[..8] != MAGIC {
            return Err(invalid(
                "no DIMRADWS magic: not a worker state written by dimrad record".into(),
            ));
        }
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4"));
        let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8"));
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(invalid(format!(
                "format version {version}: this build reads version {FORMAT_VERSION}"
            )));
        }
        let length = u32_at(28) as usize;
        let chain_state = &bytes[HEADER_BYTES..];
        if chain_state.len() != length {
            return Err(invalid(format!(
                "the chain state holds {} bytes, its length field says {length}",
                chain_state.len()
            )));
        }
        Ok(Self {
            first_frame_index: u64_at(12),
            first_frame_offset_ns: u64_at(20),
            chain_state: chain_state.to_vec(),
        })
    }

    /// Reads and parses `path`.
    pub fn read(path: &Path) -> Result<Self, RecordingError> {
        let bytes = std::fs::read(path).map_err(RecordingError::io(path))?;
        Self::from_bytes(&bytes, &path.display().to_string())
    }

    /// Writes `worker_state.bin` into `dir`, complete or not at all (written
    /// next to it, flushed to the disk, then renamed).
    pub fn write(&self, dir: &Path) -> Result<(), RecordingError> {
        let temporary = dir.join(format!("{WORKER_STATE_FILE}.new"));
        let mut file = std::fs::File::create(&temporary).map_err(RecordingError::io(&temporary))?;
        file.write_all(&self.to_bytes())
            .and_then(|()| file.sync_all())
            .map_err(RecordingError::io(&temporary))?;
        let path = dir.join(WORKER_STATE_FILE);
        std::fs::rename(&temporary, &path).map_err(RecordingError::io(&path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_damaged_file_is_refused_with_what_is_wrong() {
        let saved = WorkerStateFile {
            first_frame_index: 7,
            first_frame_offset_ns: 700_000_000,
            chain_state: vec![9; 100],
        };
        let bytes = saved.to_bytes();
        let error = |bytes: &[u8]| {
            WorkerStateFile::from_bytes(bytes, "r/worker_state.bin")
                .unwrap_err()
                .to_string()
        };
        assert!(error(&bytes[..10]).contains("expected a header"));
        assert!(error(&bytes[..bytes.len() - 1]).contains("its length field says 100"));
        let mut other = bytes.clone();
        other[0] = b'X';
        assert!(error(&other).contains("magic"));
        let mut newer = bytes.clone();
        newer[8] = 2;
        assert!(error(&newer).starts_with("r/worker_state.bin: format version 2"));
        let dir = tempfile::tempdir().unwrap();
        saved.write(dir.path()).unwrap();
        assert_eq!(
            WorkerStateFile::read(&dir.path().join(WORKER_STATE_FILE)).unwrap(),
            saved
        );
    }
}
