//! Why opening a node, a lock or a port failed, and why a frame could not
//! be published or received: the errors every module of the crate shares.

use std::io;
use std::path::PathBuf;

use iceoryx2::config::ConfigCreationError;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use thiserror::Error;

/// Why [`crate::Ipc::open`] failed.
#[derive(Debug, Error)]
pub enum IpcOpenError {
    /// Another instance of this process runs in the same deployment
    /// ([`crate::Ipc::open_exclusive`]).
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
    #[error("iceoryx2 configuration {path:?} could not be loaded: {source}")]
    Config {
        /// The path given.
        path: PathBuf,
        /// iceoryx2's reason.
        #[source]
        source: ConfigCreationError,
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
    #[error("iceoryx2 node {name:?} could not be created: {source}")]
    Node {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: NodeCreationFailure,
    },
    /// The settings ask for a transport this program was built without.
    #[error(
        "the {transport} transport is not part of this build (dimrad-ipc's `unix-socket` \
         feature is off): use transport = \"shared-memory\", or a build with the feature \
         (the bench and the system tests have it)"
    )]
    TransportNotBuilt {
        /// The transport's name.
        transport: &'static str,
    },
}

/// Why [`crate::instance::InstanceLock::acquire`] failed.
#[derive(Debug, Error)]
pub enum InstanceLockError {
    /// Another process holds the lock: the instance is running.
    #[error(
        "{role} is already running with service prefix {prefix:?}{}: stop it first, or give \
         this one another prefix (--ipc-prefix) (lock file {})",
        holder.map(|pid| format!(" (process {pid})")).unwrap_or_default(),
        path.display()
    )]
    Held {
        /// What runs (`dimrad run`, a service's name).
        role: String,
        /// The service prefix.
        prefix: String,
        /// The holder's process id, as it wrote it.
        holder: Option<u32>,
        /// The lock file.
        path: PathBuf,
    },
    /// The lock file could not be created or locked.
    #[error("the instance lock {} could not be taken: {source}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
}

/// Why a port could not be created.
#[derive(Debug, Error)]
pub enum PortError {
    /// The prefix and topic do not form a valid iceoryx2 service name.
    #[error("{service:?} is not a valid iceoryx2 service name")]
    BadServiceName {
        /// The rejected name.
        service: String,
    },
    /// The service exists with another layout version: the processes were
    /// built from different versions of dimrad-ipc.
    #[error(
        "service {service:?} carries payload layout version {found}, this program was built \
         for version {expected}: rebuild and restart every DimRad process together"
    )]
    LayoutVersionMismatch {
        /// The service.
        service: String,
        /// This program's [`crate::payload::Payload::LAYOUT_VERSION`].
        expected: u32,
        /// The service's version (`"none"` or the raw text if unreadable).
        found: String,
    },
    /// The service exists with another payload type or size.
    #[error(
        "service {service:?} exists with another payload type or size than this program's \
         {type_name}: a process built from another version (or another program) holds it; \
         stop it, or rebuild and restart every DimRad process together"
    )]
    IncompatibleTypes {
        /// The service.
        service: String,
        /// This program's payload type.
        type_name: &'static str,
    },
    /// The publish-subscribe service could not be opened or created.
    #[error("service {service:?} could not be opened or created: {source}")]
    PublishSubscribe {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The paired event service could not be opened or created.
    #[error("event service {service:?} could not be opened or created: {source}")]
    Event {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// The publisher could not be created (e.g. too many publishers).
    #[error("publisher on {service:?} could not be created: {source}")]
    Publisher {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: PublisherCreateError,
    },
    /// The subscriber could not be created (e.g. too many subscribers).
    #[error("subscriber on {service:?} could not be created: {source}")]
    Subscriber {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: SubscriberCreateError,
    },
    /// The notifier could not be created.
    #[error("notifier on {service:?} could not be created: {source}")]
    Notifier {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: NotifierCreateError,
    },
    /// The listener could not be created.
    #[error("listener on {service:?} could not be created: {source}")]
    Listener {
        /// The event service.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: ListenerCreateError,
    },
    /// The subscriber's wake-up descriptor is not open (iceoryx2's
    /// listener or the socket gave none).
    #[error("subscriber on {service:?}: its wake-up descriptor {fd} is not open")]
    WakeSource {
        /// The service.
        service: String,
        /// The descriptor number.
        fd: i32,
    },
    /// A port of the Unix-socket transport could not be set up.
    #[error("Unix-socket port on {service:?}: {source}")]
    Socket {
        /// The service.
        service: String,
        /// What failed.
        #[source]
        source: SocketSetupError,
    },
}

/// What failed while a port of the Unix-socket transport was set up.
#[derive(Debug, Error)]
pub enum SocketSetupError {
    /// The port's abstract socket name is longer than Linux accepts.
    #[error(
        "the socket name {name:?} is longer than the {max_bytes} bytes Linux accepts: use a \
         shorter service prefix"
    )]
    NameTooLong {
        /// The name.
        name: String,
        /// The longest name Linux accepts, bytes.
        max_bytes: usize,
    },
    /// The kernel refused the name.
    #[error("the socket name {name:?} is not usable: {source}")]
    BadName {
        /// The name.
        name: String,
        /// The kernel's reason.
        #[source]
        source: io::Error,
    },
    /// Every port name of the role is bound by another port.
    #[error("all {count} {role} are connected")]
    AllConnected {
        /// `publishers` or `subscribers`.
        role: &'static str,
        /// How many names the role has.
        count: usize,
    },
    /// A socket could not be created, bound or configured.
    #[error("cannot {action}: {source}")]
    Os {
        /// What the port tried (e.g. `bind a socket`).
        action: &'static str,
        /// The kernel's reason.
        #[source]
        source: io::Error,
    },
}

/// Why [`crate::port::FramePublisher::publish`] failed; no subscriber got
/// the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PublishError {
    /// No sample could be loaned (all are held by slow subscribers).
    #[error("no shared-memory sample could be loaned: {0}")]
    Loan(#[source] LoanError),
    /// The sample could not be delivered.
    #[error("the sample could not be sent: {0}")]
    Send(#[source] SendError),
    /// The frame was sent but the wake-up event could not be signalled.
    #[error("the frame was sent but its wake-up event failed: {0}")]
    Notify(#[source] NotifierNotifyError),
    /// Every subscriber's socket refused the frame, at least one for
    /// another reason than a full queue (Unix-socket transport; the errno).
    #[error("no subscriber's socket took the frame: {}", io::Error::from_raw_os_error(*.0))]
    Socket(i32),
}

/// Why [`crate::port::FrameSubscriber::receive`] or
/// [`crate::port::FrameSubscriber::wait`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ReceiveFrameError {
    /// iceoryx2 could not receive, or (both transports) the caller holds
    /// as many frames as it may (`ExceedsMaxBorrows`).
    #[error("receiving failed: {0}")]
    Receive(#[source] ReceiveError),
    /// A frame carries another layout version than this program's.
    #[error("a frame carries payload layout version {found}, expected {expected}")]
    LayoutVersion {
        /// This program's version.
        expected: u32,
        /// The frame's version.
        found: u32,
    },
    /// Waiting on the listener failed.
    #[error("waiting for frames failed: {0}")]
    Wait(#[source] ListenerWaitError),
    /// Reading or polling the socket failed (Unix-socket transport; the errno).
    #[error("receiving from the socket failed: {}", io::Error::from_raw_os_error(*.0))]
    Socket(i32),
}
