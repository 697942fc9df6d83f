//! Where a deployment's services are: the iceoryx2 configuration, the
//! service prefix and the [`Transport`], and loading that configuration.

use std::path::{Path, PathBuf};

use iceoryx2::prelude::*;

use crate::error::IpcOpenError;

/// The iceoryx2 configuration the processes load unless told otherwise,
/// relative to the working directory (the repository, or the install dir).
pub const DEFAULT_ICEORYX2_CONFIG: &str = "config/iceoryx2.toml";
/// The service-name prefix of a normal run.
pub const DEFAULT_SERVICE_PREFIX: &str = "dimrad";

/// How frames travel between the processes.
///
/// Settings files and command lines name it ([`Transport::NAMES`],
/// [`core::str::FromStr`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 shared memory: frames are written in place and never copied.
    #[default]
    SharedMemory,
    /// Unix domain datagram sockets: each frame is copied into the kernel
    /// and out again, once per subscriber. The reference the zero-copy
    /// design is measured against (`dimrad bench latency`).
    UnixSocket,
}

impl Transport {
    /// Every transport, in the order of their names in [`Transport::NAMES`].
    pub const ALL: [Self; 2] = [Self::SharedMemory, Self::UnixSocket];
    /// Every transport's name in settings files and on the command line.
    pub const NAMES: [&'static str; 2] = ["shared-memory", "unix-socket"];

    /// The name in settings files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::SharedMemory => Self::NAMES[0],
            Self::UnixSocket => Self::NAMES[1],
        }
    }
}

/// A name that is no [`Transport`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no transport {0:?} (expected shared-memory or unix-socket)")]
pub struct UnknownTransport(pub String);

impl core::str::FromStr for Transport {
    type Err = UnknownTransport;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|transport| transport.name() == name)
            .ok_or_else(|| UnknownTransport(name.to_owned()))
    }
}

/// Where the iceoryx2 configuration comes from, which prefix separates
/// this deployment's services from every other run on the machine (tests
/// give each run a unique prefix), and the transport.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcSettings {
    /// The iceoryx2 configuration file (sets iceoryx2's global prefix and
    /// root path for DimRad).
    pub iceoryx2_config: PathBuf,
    /// The first component of every service name: `{prefix}/radar/cube`.
    pub service_prefix: String,
    /// How the frames travel (every process of a deployment uses the same).
    pub transport: Transport,
}

impl Default for IpcSettings {
    fn default() -> Self {
        Self {
            iceoryx2_config: PathBuf::from(DEFAULT_ICEORYX2_CONFIG),
            service_prefix: DEFAULT_SERVICE_PREFIX.to_owned(),
            transport: Transport::default(),
        }
    }
}

impl IpcSettings {
    /// Settings for a test or benchmark of this repository: its
    /// `config/iceoryx2.toml` by absolute path (any working directory works)
    /// and a [`unique_service_prefix`], so that runs never meet.
    pub fn isolated(label: &str) -> Self {
        Self {
            iceoryx2_config: PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../config/iceoryx2.toml"
            )),
            service_prefix: unique_service_prefix(label),
            transport: Transport::default(),
        }
    }
}

/// A service prefix no other test, benchmark or run on this machine uses:
/// `{label}-{process id}-{call number}`.
pub fn unique_service_prefix(label: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NEXT: AtomicU32 = AtomicU32::new(0);
    format!(
        "{label}-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

/// Loads the iceoryx2 configuration file at `path`.
pub(crate) fn load_config(path: &Path) -> Result<Config, IpcOpenError> {
    let bad_path = || IpcOpenError::BadConfigPath {
        path: path.to_owned(),
    };
    let text = path.to_str().ok_or_else(bad_path)?;
    let file_path = FilePath::new(text.as_bytes()).map_err(|_| bad_path())?;
    Config::from_file(&file_path).map_err(|source| IpcOpenError::Config {
        path: path.to_owned(),
        source,
    })
}
