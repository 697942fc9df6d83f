//! What a sample looks like beyond the leg: the zenoh key the bridge
//! publishes it under, its encoding (the type name as the schema), its
//! attachment (the layout version), and its bytes, the same as in shared
//! memory. The bridge writes these and the remote subscribers check them,
//! as local consumers check the iceoryx2 service's type and attribute.
//!
//! ```
//! use dimrad_client::wire;
//! use dimrad_client::StairEvent;
//!
//! assert_eq!(wire::key::<StairEvent>("left"), "dimrad/left/stairs/events");
//! assert_eq!(wire::raw_encoding::<StairEvent>(), "application/octet-stream;dimrad.StairEvent");
//! assert_eq!(wire::attachment::<StairEvent>(), "dimrad.layout-version=2");
//! let event = StairEvent::EMPTY;
//! assert_eq!(wire::from_bytes::<StairEvent>(wire::bytes_of(&event))?.header, event.header);
//! # Ok::<(), wire::WireError>(())
//! ```

use core::mem::{size_of, MaybeUninit};

use dimrad_ipc::payload::Payload;
use dimrad_ipc::port::LAYOUT_VERSION_KEY;
use iceoryx2::prelude::ZeroCopySend;
use thiserror::Error;

/// The first chunk of every key: `dimrad/<leg-id>/<topic>`.
pub const KEY_ROOT: &str = "dimrad";

/// The MIME type of a sample's own bytes.
pub const RAW_MIME: &str = "application/octet-stream";

/// The MIME type of a sample as JSON.
pub const JSON_MIME: &str = "application/json";

/// The key of `T`'s samples from the leg `leg_id`.
pub fn key<T: Payload>(leg_id: &str) -> String {
    format!("{KEY_ROOT}/{leg_id}/{}", T::TOPIC)
}

/// `T`'s type name (`dimrad.StairEvent`), as iceoryx2 knows it.
pub fn type_name<T: Payload>() -> &'static str {
    // SAFETY: only reads the name the derive macro generated.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The encoding of `T`'s own bytes: `application/octet-stream;<type name>`.
pub fn raw_encoding<T: Payload>() -> String {
    format!("{RAW_MIME};{}", type_name::<T>())
}

/// The encoding of `T` as JSON: `application/json;<type name>`.
pub fn json_encoding<T: Payload>() -> String {
    format!("{JSON_MIME};{}", type_name::<T>())
}

/// The attachment of every sample of `T`: `dimrad.layout-version=<N>`,
/// the key and value of the iceoryx2 service's attribute.
pub fn attachment<T: Payload>() -> String {
    format!("{LAYOUT_VERSION_KEY}={}", T::LAYOUT_VERSION)
}

/// The layout version an attachment states, if it is one.
pub fn attachment_version(attachment: &[u8]) -> Option<u32> {
    let text = core::str::from_utf8(attachment).ok()?;
    text.strip_prefix(LAYOUT_VERSION_KEY)?
        .strip_prefix('=')?
        .parse()
        .ok()
}

/// The bytes of `frame`, as they are in shared memory.
pub fn bytes_of<T: Payload>(frame: &T) -> &[u8] {
    // SAFETY: a Payload is repr(C) plain old data without padding bytes
    // (the trait's contract): every byte of it is initialised.
    unsafe { core::slice::from_raw_parts((frame as *const T).cast::<u8>(), size_of::<T>()) }
}

/// Why bytes received are no `T` of this build.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WireError {
    /// Not as many bytes as the type has.
    #[error("{found} bytes received, a {type_name} of this build has {expected}")]
    Size {
        /// The type.
        type_name: &'static str,
        /// Its size in this build.
        expected: usize,
        /// Bytes received.
        found: usize,
    },
    /// The header states another layout version.
    #[error(
        "a {type_name} of layout version {found} arrived, this consumer was built for \
         {expected}: rebuild the consumer against the same DimRad version"
    )]
    LayoutVersion {
        /// The type.
        type_name: &'static str,
        /// This build's version.
        expected: u32,
        /// The header's version.
        found: u32,
    },
}

/// The `T` whose own bytes are `bytes`, checked for its size and the
/// layout version in its header.
pub fn from_bytes<T: Payload>(bytes: &[u8]) -> Result<T, WireError> {
    if bytes.len() != size_of::<T>() {
        return Err(WireError::Size {
            type_name: type_name::<T>(),
            expected: size_of::<T>(),
            found: bytes.len(),
        });
    }
    let mut frame = MaybeUninit::<T>::uninit();
    // SAFETY: exactly size_of::<T>() bytes are copied into the frame, and
    // every bit pattern of that size is a valid T (Payload's contract).
    let frame = unsafe {
        core::ptr::copy_nonoverlapping(
            bytes.as_ptr(),
            frame.as_mut_ptr().cast::<u8>(),
            size_of::<T>(),
        );
        frame.assume_init()
    };
    let found = frame.header().layout_version;
    if found != T::LAYOUT_VERSION {
        return Err(WireError::LayoutVersion {
            type_name: type_name::<T>(),
            expected: T::LAYOUT_VERSION,
            found,
        });
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dimrad_ipc::events::{DeadlineReport, StairEvent};

    #[test]
    fn bytes_round_trip_and_wrong_ones_are_named() {
        let mut event = StairEvent::EMPTY;
        event.header.frame_index = 41;
        event.t_s = 4.1;
        let back = from_bytes::<StairEvent>(bytes_of(&event)).unwrap();
        assert_eq!(back.header.frame_index, 41);
        assert_eq!(back.t_s, 4.1);
        let short = &bytes_of(&event)[..100];
        assert!(matches!(
            from_bytes::<StairEvent>(short),
            Err(WireError::Size { found: 100, .. })
        ));
        event.header.layout_version += 1;
        assert!(matches!(
            from_bytes::<StairEvent>(bytes_of(&event)),
            Err(WireError::LayoutVersion { .. })
        ));
    }

    #[test]
    fn the_attachment_states_the_layout_version() {
        assert_eq!(
            attachment_version(attachment::<DeadlineReport>().as_bytes()),
            Some(<DeadlineReport as Payload>::LAYOUT_VERSION)
        );
        for bad in [
            "",
            "dimrad.layout-version",
            "dimrad.layout-version=x",
            "v=2",
        ] {
            assert_eq!(attachment_version(bad.as_bytes()), None, "{bad}");
        }
        assert_eq!(
            key::<DeadlineReport>("leg-1"),
            "dimrad/leg-1/deadline/report"
        );
    }
}
