//! The sending ends of the reference streams, run by the peer process
//! (`dimrad bench reference-peer`): one iceoryx2 publisher, or one Unix
//! domain socket, sending a stream on its [`HopSchedule`].

use std::io::Write;
use std::os::unix::net::UnixStream;

use anyhow::Context;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::{Ipc, IpcSettings};

use crate::hop::{HopSchedule, ReferencePayload, STAMP_BYTES};

/// The sender's half of an iceoryx2 reference stream of `T` (service
/// `{prefix}/{T::TOPIC}` of `settings`, which must be the bench's own
/// prefix), run by the peer: opens the publisher, fixes the start, tells it
/// to `ready` and sends every frame of `schedule`; returns the frames sent.
pub fn send_iceoryx2<T: ReferencePayload>(
    settings: &IpcSettings,
    schedule: HopSchedule,
    cube_samples: usize,
    ready: &mut dyn FnMut(u64) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let ipc = Ipc::open(settings, "bench-reference-publisher")?;
    let mut publisher = ipc.publisher::<T>(Stage::ReaderPublish)?;
    let schedule = schedule.started();
    ready(schedule.start_ns_or_soon())?;
    for index in 0..schedule.frames {
        schedule.wait_for(index);
        publisher
            .publish(|frame| {
                frame.header_mut().frame_index = index;
                frame.header_mut().t_ns = monotonic_ns();
                frame.fill(cube_samples);
            })
            .with_context(|| format!("cannot publish reference frame {index} on {}", T::TOPIC))?;
    }
    Ok(schedule.frames)
}

/// The sender's half of the Unix-socket stream, run by the peer: tells
/// `ready` when frame 0 is due, then writes `frame_bytes` (at least 8) per
/// frame of `schedule` into `stream`, its send stamp in the first 8;
/// returns the frames sent.
pub fn send_unix_socket(
    stream: &mut UnixStream,
    frame_bytes: usize,
    schedule: HopSchedule,
    ready: &mut dyn FnMut(u64) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let mut frame = vec![0x5au8; frame_bytes.max(STAMP_BYTES)];
    let schedule = schedule.started();
    ready(schedule.start_ns_or_soon())?;
    for index in 0..schedule.frames {
        schedule.wait_for(index);
        frame[..STAMP_BYTES].copy_from_slice(&monotonic_ns().to_ne_bytes());
        stream
            .write_all(&frame)
            .with_context(|| format!("cannot write reference frame {index} to the Unix socket"))?;
    }
    Ok(schedule.frames)
}
