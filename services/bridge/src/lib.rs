//! The bridge to other machines: the leg's stair events and deadline
//! reports (and, with `[bridge] targets`, each frame's target list) taken
//! from iceoryx2 and republished on zenoh under `dimrad/<leg-id>/<topic>`
//! (docs/ipc.md, "Beyond the leg").
//!
//! - The payload is each sample's own bytes; the encoding names the type
//!   (`application/octet-stream;dimrad.StairEvent`) and the attachment its
//!   layout version (`dimrad.layout-version=2`), as `dimrad_client::wire`
//!   defines them. With `encoding = "json"` the payload is one JSON object
//!   (`application/json;dimrad.StairEvent`).
//! - One-way: the bridge declares zenoh publishers only, and publishes on
//!   iceoryx2 nothing at all: nothing received over the network reaches
//!   the leg's services.
//! - It never holds the pipeline back: its iceoryx2 subscribers lose their
//!   oldest samples when it falls behind (safe overflow), and its zenoh
//!   publishers drop what a slow network or reader cannot take
//!   (`CongestionControl::Drop`). It runs at normal priority.
//!
//! - [`cli`]: the command line and its overrides of `[bridge]`.
//! - [`run`]: the loop until SIGINT/SIGTERM, returning a [`BridgeSummary`].

pub mod cli;

use std::path::PathBuf;
use std::time::Duration;

use dimrad_client::{view, wire};
use dimrad_ipc::events::{DeadlineReport, StairEvent, StairTargets};
use dimrad_ipc::payload::Payload;
use dimrad_ipc::port::{FrameSubscriber, PortError, ReceiveFrameError};
use dimrad_ipc::{Ipc, IpcOpenError, IpcSettings};
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::bridge::{BridgeEncoding, BridgeSettings};
use serde::Serialize;
use thiserror::Error;
use zenoh::bytes::{Encoding, ZBytes};
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

/// The bridge's iceoryx2 node (one bridge per service prefix).
pub const NODE_NAME: &str = "bridge";

/// How long the loop waits for a stair event before it looks at the
/// reports and the shutdown flag again.
const WAIT: Duration = Duration::from_millis(50);

/// Why the bridge stopped.
#[derive(Debug, Error)]
pub enum BridgeError {
    /// The zenoh configuration file could not be read or is invalid.
    #[error("{}: invalid zenoh configuration", path.display())]
    ZenohConfig {
        /// The file.
        path: PathBuf,
        /// zenoh's message.
        #[source]
        error: zenoh::Error,
    },
    /// The zenoh session could not be opened (e.g. the listen endpoint is
    /// taken, or a TLS file is missing).
    #[error("cannot open the zenoh session of {}", path.display())]
    ZenohOpen {
        /// The configuration file.
        path: PathBuf,
        /// zenoh's message.
        #[source]
        error: zenoh::Error,
    },
    /// A zenoh publisher could not be declared.
    #[error("cannot declare the zenoh publisher of {key}")]
    Publisher {
        /// The key.
        key: String,
        /// zenoh's message.
        #[source]
        error: zenoh::Error,
    },
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Ipc(#[from] IpcOpenError),
    /// An iceoryx2 service could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// Receiving from iceoryx2 failed.
    #[error(transparent)]
    Receive(#[from] ReceiveFrameError),
}

/// Counters of one run, printed as one JSON line when the bridge stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct BridgeSummary {
    /// Stair events published on zenoh.
    pub stair_events_forwarded: u64,
    /// Deadline reports published on zenoh.
    pub deadline_reports_forwarded: u64,
    /// Target lists published on zenoh (`[bridge] targets`).
    pub targets_forwarded: u64,
    /// Samples zenoh refused to publish (the session failed).
    pub publish_errors: u64,
    /// Samples the bridge lost on iceoryx2 because it read too slowly.
    pub samples_lost: u64,
}

/// Everything [`run`] needs besides the settings.
#[derive(Debug)]
pub struct BridgeOptions {
    /// iceoryx2 configuration and service prefix.
    pub ipc: IpcSettings,
    /// Raised by SIGINT/SIGTERM.
    pub shutdown: Shutdown,
}

impl From<dimrad_runtime::startup::Started> for BridgeOptions {
    /// The start-up's IPC settings and shutdown flag.
    fn from(started: dimrad_runtime::startup::Started) -> Self {
        Self {
            ipc: started.ipc,
            shutdown: started.shutdown,
        }
    }
}

/// One topic taken from iceoryx2 and put on zenoh.
struct Forward<T: Payload> {
    subscriber: FrameSubscriber<T>,
    publisher: Publisher<'static>,
    attachment: ZBytes,
    /// The JSON form of a sample when `encoding = "json"`.
    json: Option<fn(&T) -> String>,
    forwarded: u64,
    errors: u64,
}

impl<T: Payload> Forward<T> {
    fn open(
        ipc: &Ipc,
        session: &Session,
        settings: &BridgeSettings,
        json: fn(&T) -> String,
    ) -> Result<Self, BridgeError> {
        let key = wire::key::<T>(&settings.leg_id);
        let (encoding, json) = match settings.encoding {
            BridgeEncoding::Raw => (wire::raw_encoding::<T>(), None),
            BridgeEncoding::Json => (wire::json_encoding::<T>(), Some(json)),
        };
        let publisher = session
            .declare_publisher(key.clone())
            .encoding(Encoding::from(encoding))
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::Data)
            .express(true)
            .wait()
            .map_err(|error| BridgeError::Publisher {
                key: key.clone(),
                error,
            })?;
        tracing::info!(from = %ipc.service_name::<T>(), to = %key, "bridging");
        Ok(Self {
            subscriber: ipc.subscriber::<T>()?,
            publisher,
            attachment: ZBytes::from(wire::attachment::<T>()),
            json,
            forwarded: 0,
            errors: 0,
        })
    }

    /// Publishes every queued sample.
    fn drain(&mut self) -> Result<(), BridgeError> {
        while let Some(frame) = self.subscriber.receive()? {
            let payload = match self.json {
                Some(json) => json(&frame).into_bytes(),
                None => wire::bytes_of(&*frame).to_vec(),
            };
            match self
                .publisher
                .put(payload)
                .attachment(self.attachment.clone())
                .wait()
            {
                Ok(()) => self.forwarded += 1,
                Err(error) => {
                    if self.errors == 0 {
                        tracing::warn!(key = %self.publisher.key_expr(), %error, "zenoh refused a sample (logged once)");
                    }
                    self.errors += 1;
                }
            }
        }
        Ok(())
    }
}

/// Opens the zenoh session of `settings`' configuration file.
pub fn open_session(settings: &BridgeSettings) -> Result<Session, BridgeError> {
    let path = &settings.zenoh_config;
    let config = zenoh::Config::from_file(path).map_err(|error| BridgeError::ZenohConfig {
        path: path.clone(),
        error,
    })?;
    zenoh::open(config)
        .wait()
        .map_err(|error| BridgeError::ZenohOpen {
            path: path.clone(),
            error,
        })
}

/// Runs the bridge until shutdown.
pub fn run(
    settings: &BridgeSettings,
    options: &BridgeOptions,
) -> Result<BridgeSummary, BridgeError> {
    let session = open_session(settings)?;
    let ipc = Ipc::open_exclusive(&options.ipc, NODE_NAME)?;
    let mut events = Forward::<StairEvent>::open(&ipc, &session, settings, view::event_json)?;
    let mut reports =
        Forward::<DeadlineReport>::open(&ipc, &session, settings, view::deadline_report_json)?;
    let mut targets = settings
        .targets
        .then(|| Forward::<StairTargets>::open(&ipc, &session, settings, view::targets_json))
        .transpose()?;
    tracing::info!(zenoh_config = %settings.zenoh_config.display(), "bridge ready");
    while !options.shutdown.is_requested() {
        events.subscriber.wait(WAIT)?;
        events.drain()?;
        reports.drain()?;
        if let Some(targets) = targets.as_mut() {
            targets.drain()?;
        }
    }
    let targets_forwarded = targets.as_ref().map_or(0, |t| t.forwarded);
    Ok(BridgeSummary {
        stair_events_forwarded: events.forwarded,
        deadline_reports_forwarded: reports.forwarded,
        targets_forwarded,
        publish_errors: events.errors + reports.errors + targets.as_ref().map_or(0, |t| t.errors),
        samples_lost: events.subscriber.frames_lost()
            + reports.subscriber.frames_lost()
            + targets.as_ref().map_or(0, |t| t.subscriber.frames_lost()),
    })
}
