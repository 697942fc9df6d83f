//! Node creation from `config/iceoryx2.toml` and the service names of one
//! DimRad deployment.

use std::path::{Path, PathBuf};

use iceoryx2::config::ConfigCreationError;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::*;
use thiserror::Error;

use crate::instance::{InstanceLock, InstanceLockError};
use crate::payload::Payload;
use crate::port::{Connections, FramePublisher, FrameSubscriber, PortError};
use crate::trace::Stage;

/// The iceoryx2 configuration the processes load unless told otherwise,
/// relative to the working directory (the repository, or the install dir).
pub const DEFAULT_ICEORYX2_CONFIG: &str = "config/iceoryx2.toml";
/// The service-name prefix of a normal run.
pub const DEFAULT_SERVICE_PREFIX: &str = "dimrad";

/// How frames travel between the processes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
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

/// Why [`Ipc::open`] failed.
#[derive(Debug, Error)]
pub enum IpcOpenError {
    /// Another instance of this process runs in the same deployment
    /// ([`Ipc::open_exclusive`]).
    #[error(transparent)]
    AlreadyRunning(#[from] InstanceLockError),
    /// The configuration path is not a valid iceoryx2 file path (too long,
    /// not UTF-8, or with characters iceoryx2 refuses).
    #[error("iceoryx2 configuration path {path:?} is not usable by iceoryx2")]
    BadConfigPath {
        /// The path given.
        path: PathBuf,
    },
    /// The configuration file could not be read or parsed.
    #[error("iceoryx2 configuration {path:?} could not be loaded: {error:?}")]
    Config {
        /// The path given.
        path: PathBuf,
        /// iceoryx2's reason.
        error: ConfigCreationError,
    },
    /// The service prefix is empty or contains a `/`.
    #[error("service prefix {prefix:?} must be non-empty and free of '/'")]
    BadPrefix {
        /// The prefix given.
        prefix: String,
    },
    /// The node name is not a valid iceoryx2 node name.
    #[error("node name {name:?} is not a valid iceoryx2 node name")]
    BadNodeName {
        /// The name given.
        name: String,
    },
    /// iceoryx2 could not create the node.
    #[error("iceoryx2 node {name:?} could not be created: {error:?}")]
    Node {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        error: NodeCreationFailure,
    },
}

/// One process's iceoryx2 node and the services of its deployment.
///
/// Signal handling is left to the process (`Shutdown` of dimrad-runtime):
/// the node installs no handler of its own.
#[derive(Debug)]
pub struct Ipc {
    node: Node<ipc::Service>,
    service_prefix: String,
    transport: Transport,
    /// Held by the one instance of a service ([`Ipc::open_exclusive`]).
    _instance: Option<InstanceLock>,
}

impl Ipc {
    /// Loads the iceoryx2 configuration of `settings` and creates the node
    /// `node_name` (e.g. `dimrad-radar-reader`).
    pub fn open(settings: &IpcSettings, node_name: &str) -> Result<Self, IpcOpenError> {
        let config = load_config(&settings.iceoryx2_config)?;
        let prefix = &settings.service_prefix;
        if prefix.is_empty() || prefix.contains('/') {
            return Err(IpcOpenError::BadPrefix {
                prefix: prefix.clone(),
            });
        }
        let name = NodeName::new(node_name).map_err(|_| IpcOpenError::BadNodeName {
            name: node_name.to_owned(),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|error| IpcOpenError::Node {
                name: node_name.to_owned(),
                error,
            })?;
        Ok(Self {
            node,
            service_prefix: prefix.clone(),
            transport: settings.transport,
            _instance: None,
        })
    }

    /// As [`Ipc::open`], for a process of which a deployment runs one
    /// instance (every service): first takes the [`InstanceLock`] named
    /// after `node_name`, so that a second copy stops before it opens a
    /// service, naming the first one's process id.
    pub fn open_exclusive(settings: &IpcSettings, node_name: &str) -> Result<Self, IpcOpenError> {
        let instance = InstanceLock::acquire(settings, node_name)?;
        Ok(Self {
            _instance: Some(instance),
            ..Self::open(settings, node_name)?
        })
    }

    /// The underlying iceoryx2 node (for WaitSets and services of later crates).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// How this process's ports carry frames.
    pub fn transport(&self) -> Transport {
        self.transport
    }

    /// The service prefix of this deployment.
    pub fn service_prefix(&self) -> &str {
        &self.service_prefix
    }

    /// The full name of `T`'s publish-subscribe service: `{prefix}/{T::TOPIC}`.
    pub fn service_name<T: Payload>(&self) -> String {
        format!("{}/{}", self.service_prefix, T::TOPIC)
    }

    /// A publisher of `T` that stamps `stage` in every frame's trace when it
    /// sends it (the readers stamp [`Stage::ReaderPublish`]).
    pub fn publisher<T: Payload>(&self, stage: Stage) -> Result<FramePublisher<T>, PortError> {
        FramePublisher::create(&self.node, self.transport, &self.service_name::<T>(), stage)
    }

    /// A subscriber of `T` with its wake-up listener.
    pub fn subscriber<T: Payload>(&self) -> Result<FrameSubscriber<T>, PortError> {
        FrameSubscriber::create(&self.node, self.transport, &self.service_name::<T>())
    }

    /// How many publishers and subscribers `T`'s service has now (opening
    /// or creating it): lets a supervisor start a process only once the
    /// ones it depends on are connected.
    pub fn connections<T: Payload>(&self) -> Result<Connections, PortError> {
        crate::port::connections::<T>(&self.node, self.transport, &self.service_name::<T>())
    }
}

pub(crate) fn load_config(path: &Path) -> Result<Config, IpcOpenError> {
    let bad_path = || IpcOpenError::BadConfigPath {
        path: path.to_owned(),
    };
    let text = path.to_str().ok_or_else(bad_path)?;
    let file_path = FilePath::new(text.as_bytes()).map_err(|_| bad_path())?;
    Config::from_file(&file_path).map_err(|error| IpcOpenError::Config {
        path: path.to_owned(),
        error,
    })
}
