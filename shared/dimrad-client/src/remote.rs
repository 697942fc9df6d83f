//! Stair events (and the other samples the bridge republishes) on another
//! machine, over zenoh: [`RemoteStairEvents`] offers what [`crate::StairEvents`]
//! offers locally — blocking, with a timeout, or without waiting — for the
//! samples `dimrad-bridge` publishes under `dimrad/<leg-id>/...`.
//!
//! Each sample is checked as a local consumer checks the iceoryx2 service:
//! its encoding must name the type (`application/octet-stream;dimrad.StairEvent`),
//! its attachment and its header this build's layout version.
//!
//! ```no_run
//! use core::time::Duration;
//! use dimrad_client::remote::RemoteStairEvents;
//!
//! let events = RemoteStairEvents::connect("tcp/192.168.7.2:7447", "leg")?;
//! while let Some(event) = events.receive_timeout(Duration::from_secs(1))? {
//!     println!("frame {}: {:?}", event.header.frame_index, event.fused.get());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A reader that falls behind loses its oldest samples
//! ([`RemoteSubscriber::events_lost`]); the bridge drops what a slow
//! network cannot take, and the leg never waits for either.

use core::cell::Cell;
use core::time::Duration;

use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::Payload;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use thiserror::Error;
use zenoh::bytes::Encoding;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::wire::{self, WireError};

/// The remote subscription to a leg's stair events.
pub type RemoteStairEvents = RemoteSubscriber<StairEvent>;

/// Why a remote subscriber could not be made.
#[derive(Debug, Error)]
pub enum RemoteConnectError {
    /// The endpoint is no zenoh endpoint, or the configuration is invalid.
    #[error("invalid zenoh configuration ({what})")]
    Config {
        /// What was being set.
        what: String,
        /// zenoh's message.
        #[source]
        error: zenoh::Error,
    },
    /// The leg id is no key chunk.
    #[error(
        "{0:?} is no leg id: it must be one chunk of a zenoh key (no '/', '*', '$', '?', '#')"
    )]
    LegId(String),
    /// The zenoh session could not be opened (nothing listens at the
    /// endpoint, TLS or authentication failed).
    #[error("cannot open the zenoh session")]
    Open(#[source] zenoh::Error),
    /// The subscriber could not be declared.
    #[error("cannot subscribe to {key}")]
    Subscribe {
        /// The key.
        key: String,
        /// zenoh's error.
        #[source]
        error: zenoh::Error,
    },
}

/// Why receiving failed.
#[derive(Debug, Error)]
pub enum RemoteReceiveError {
    /// The sample is not of this type: the bridge publishes another type
    /// or encoding (`encoding = "json"`) under the key.
    #[error("a sample with encoding {found} arrived on {key}, expected {expected}")]
    Encoding {
        /// The key.
        key: String,
        /// The encoding this subscriber reads.
        expected: String,
        /// The sample's.
        found: String,
    },
    /// The attachment states another layout version, or none.
    #[error(
        "a sample of layout version {found} arrived on {key}, this consumer was built for \
         {expected}: rebuild the consumer against the same DimRad version"
    )]
    LayoutMismatch {
        /// The key.
        key: String,
        /// This build's version.
        expected: u32,
        /// The attachment as received.
        found: String,
    },
    /// The bytes are not a sample of this build.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The session ended.
    #[error("the zenoh subscription ended")]
    Closed(#[source] zenoh::Error),
}

/// A subscription to one kind of sample of one leg, over zenoh.
pub struct RemoteSubscriber<T: Payload> {
    subscriber: Subscriber<RingChannelHandler<Sample>>,
    key: String,
    encoding: Encoding,
    next_sequence: Cell<Option<u64>>,
    lost: Cell<u64>,
    stamp_receive: bool,
    // Declared last: dropped after the subscriber.
    _session: Session,
    _type: core::marker::PhantomData<fn() -> T>,
}

impl<T: Payload> core::fmt::Debug for RemoteSubscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RemoteSubscriber")
            .field("key", &self.key)
            .field("lost", &self.lost.get())
            .finish_non_exhaustive()
    }
}

/// A client configuration that connects to `endpoint` only (no multicast
/// scouting): e.g. `tcp/192.168.7.2:7447`.
pub fn client_config(endpoint: &str) -> Result<zenoh::Config, RemoteConnectError> {
    let mut config = zenoh::Config::default();
    let endpoints = json5_list(endpoint);
    for (key, value) in [
        ("mode", "\"client\"".to_owned()),
        ("connect/endpoints", endpoints),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        config
            .insert_json5(key, &value)
            .map_err(|error| RemoteConnectError::Config {
                what: format!("{key} = {value}"),
                error,
            })?;
    }
    Ok(config)
}

/// `["<endpoint>"]` with the endpoint's quotes and backslashes escaped.
fn json5_list(endpoint: &str) -> String {
    let escaped = endpoint.replace('\\', "\\\\").replace('"', "\\\"");
    format!("[\"{escaped}\"]")
}

impl<T: Payload> RemoteSubscriber<T> {
    /// Connects as a client to the bridge at `endpoint` and subscribes to
    /// the samples of `T` of the leg `leg_id`.
    pub fn connect(endpoint: &str, leg_id: &str) -> Result<Self, RemoteConnectError> {
        Self::open(client_config(endpoint)?, leg_id)
    }

    /// Opens a zenoh session with `config` (e.g. a TLS client's, from a
    /// file) and subscribes to the samples of `T` of the leg `leg_id`.
    pub fn open(config: zenoh::Config, leg_id: &str) -> Result<Self, RemoteConnectError> {
        if leg_id.is_empty() || leg_id.contains(['/', '*', '$', '?', '#']) {
            return Err(RemoteConnectError::LegId(leg_id.to_owned()));
        }
        let session = zenoh::open(config)
            .wait()
            .map_err(RemoteConnectError::Open)?;
        let key = wire::key::<T>(leg_id);
        let subscriber = session
            .declare_subscriber(&key)
            // As many as a local subscriber's buffer; the oldest go first.
            .with(RingChannel::new(T::SUBSCRIBER_BUFFER))
            .wait()
            .map_err(|error| RemoteConnectError::Subscribe {
                key: key.clone(),
                error,
            })?;
        Ok(Self {
            subscriber,
            key,
            encoding: Encoding::from(wire::raw_encoding::<T>()),
            next_sequence: Cell::new(None),
            lost: Cell::new(0),
            stamp_receive: false,
            _session: session,
            _type: core::marker::PhantomData,
        })
    }

    /// Stamps `ConsumerReceive` of each sample with this machine's
    /// CLOCK_MONOTONIC: meaningful only on the leg's own machine, where
    /// the clock is the leg's (the loopback bench of the bridge hop).
    pub fn stamping_receive(self) -> Self {
        Self {
            stamp_receive: true,
            ..self
        }
    }

    /// The key this subscriber reads.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// The sample checked and turned into a `T`; counts sequence gaps.
    fn decode(&self, sample: &Sample) -> Result<T, RemoteReceiveError> {
        if sample.encoding() != &self.encoding {
            return Err(RemoteReceiveError::Encoding {
                key: self.key.clone(),
                expected: self.encoding.to_string(),
                found: sample.encoding().to_string(),
            });
        }
        let attachment = sample.attachment().map(|bytes| bytes.to_bytes());
        let version = attachment.as_deref().and_then(wire::attachment_version);
        if version != Some(T::LAYOUT_VERSION) {
            return Err(RemoteReceiveError::LayoutMismatch {
                key: self.key.clone(),
                expected: T::LAYOUT_VERSION,
                found: attachment.map_or_else(
                    || "none (no attachment)".to_owned(),
                    |bytes| String::from_utf8_lossy(&bytes).into_owned(),
                ),
            });
        }
        let mut frame = wire::from_bytes::<T>(&sample.payload().to_bytes())?;
        if self.stamp_receive {
            frame
                .header_mut()
                .trace
                .stamp(Stage::ConsumerReceive, monotonic_ns());
        }
        let sequence = frame.header().sequence;
        if let Some(expected) = self.next_sequence.get() {
            // A restarted publisher counts from 0 again: not a loss.
            self.lost
                .set(self.lost.get() + sequence.saturating_sub(expected));
        }
        self.next_sequence.set(Some(sequence.wrapping_add(1)));
        Ok(frame)
    }

    /// The next sample if one is queued; never waits.
    pub fn try_receive(&self) -> Result<Option<T>, RemoteReceiveError> {
        match self.subscriber.try_recv() {
            Ok(Some(sample)) => self.decode(&sample).map(Some),
            Ok(None) => Ok(None),
            Err(error) => Err(RemoteReceiveError::Closed(error)),
        }
    }

    /// The next sample, waiting up to `timeout` for one; `None` when none came.
    pub fn receive_timeout(&self, timeout: Duration) -> Result<Option<T>, RemoteReceiveError> {
        match self.subscriber.recv_timeout(timeout) {
            Ok(Some(sample)) => self.decode(&sample).map(Some),
            Ok(None) => Ok(None),
            Err(error) => Err(RemoteReceiveError::Closed(error)),
        }
    }

    /// The next sample, waiting as long as it takes.
    pub fn receive(&self) -> Result<T, RemoteReceiveError> {
        match self.subscriber.recv() {
            Ok(sample) => self.decode(&sample),
            Err(error) => Err(RemoteReceiveError::Closed(error)),
        }
    }

    /// Samples this subscriber never saw (sequence gaps: it read too
    /// slowly, or the bridge or the network dropped them).
    pub fn events_lost(&self) -> u64 {
        self.lost.get()
    }
}
