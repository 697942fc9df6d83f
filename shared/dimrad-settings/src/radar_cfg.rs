//! The TI mmWave `.cfg` that a setting names (`radar_cfg`), read and parsed
//! in one place, so that every process names the file (and, from the
//! parser, the line) alike.
//!
//! ```
//! use dimrad_settings::radar_cfg::{read_radar_cfg, RadarCfgError};
//!
//! let error = read_radar_cfg("/nonexistent/radar.cfg".as_ref()).unwrap_err();
//! assert!(matches!(error, RadarCfgError::Read { .. }));
//! assert!(error.to_string().starts_with("cannot read radar configuration /nonexistent/radar.cfg: "));
//! ```

use std::path::{Path, PathBuf};

use dimrad_core::radar_config::{CfgError, RadarConfig};

/// Why a radar configuration file gave no configuration.
#[derive(Debug, thiserror::Error)]
pub enum RadarCfgError {
    /// The file could not be read.
    #[error("cannot read radar configuration {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is no valid configuration (the error names its line).
    #[error(transparent)]
    Parse(#[from] CfgError),
}

/// Reads and parses the `.cfg` at `path`.
pub fn read_radar_cfg(path: &Path) -> Result<RadarConfig, RadarCfgError> {
    let text = std::fs::read_to_string(path).map_err(|source| RadarCfgError::Read {
        path: path.to_owned(),
        source,
    })?;
    Ok(RadarConfig::parse(&text, &path.display().to_string())?)
}
