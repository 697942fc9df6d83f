//! One process's iceoryx2 node ([`Ipc`]) and the ports it opens on the
//! transport its settings name.

use iceoryx2::prelude::*;

use crate::config::{load_config, IpcSettings, Transport};
use crate::error::{IpcOpenError, PortError};
use crate::instance::InstanceLock;
use crate::payload::Payload;
use crate::port::{Connections, FramePublisher, FrameSubscriber};
use crate::shm::{ShmPublisher, ShmSubscriber};
#[cfg(feature = "unix-socket")]
use crate::socket::{SocketPublisher, SocketSubscriber};
use crate::trace::Stage;

/// Whether this build has `transport`.
fn built(transport: Transport) -> bool {
    match transport {
        Transport::SharedMemory => true,
        Transport::UnixSocket => cfg!(feature = "unix-socket"),
    }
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
        if !built(settings.transport) {
            return Err(IpcOpenError::TransportNotBuilt {
                transport: settings.transport.name(),
            });
        }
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
            .map_err(|source| IpcOpenError::Node {
                name: node_name.to_owned(),
                source,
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
        let service = self.service_name::<T>();
        let port: Box<dyn crate::transport::SendPort<T>> = match self.transport {
            Transport::SharedMemory => Box::new(ShmPublisher::create(&self.node, &service)?),
            #[cfg(feature = "unix-socket")]
            Transport::UnixSocket => Box::new(SocketPublisher::<T>::create(&service)?),
            #[cfg(not(feature = "unix-socket"))]
            Transport::UnixSocket => unreachable!("Ipc::open refuses a transport not built"),
        };
        Ok(FramePublisher::new(port, stage))
    }

    /// A subscriber of `T` with its wake-up listener.
    pub fn subscriber<T: Payload>(&self) -> Result<FrameSubscriber<T>, PortError> {
        let service = self.service_name::<T>();
        let port: Box<dyn crate::transport::ReceivePort<T>> = match self.transport {
            Transport::SharedMemory => Box::new(ShmSubscriber::create(&self.node, &service)?),
            #[cfg(feature = "unix-socket")]
            Transport::UnixSocket => Box::new(SocketSubscriber::<T>::create(&service)?),
            #[cfg(not(feature = "unix-socket"))]
            Transport::UnixSocket => unreachable!("Ipc::open refuses a transport not built"),
        };
        FrameSubscriber::new(port, &service)
    }

    /// How many publishers and subscribers `T`'s service has now (opening
    /// or creating it): lets a supervisor start a process only once the
    /// ones it depends on are connected.
    pub fn connections<T: Payload>(&self) -> Result<Connections, PortError> {
        let service = self.service_name::<T>();
        let (publishers, subscribers) = match self.transport {
            Transport::SharedMemory => crate::shm::connected_ports::<T>(&self.node, &service)?,
            #[cfg(feature = "unix-socket")]
            Transport::UnixSocket => crate::socket::connected_ports(&service)?,
            #[cfg(not(feature = "unix-socket"))]
            Transport::UnixSocket => unreachable!("Ipc::open refuses a transport not built"),
        };
        Ok(Connections {
            publishers,
            subscribers,
        })
    }
}
