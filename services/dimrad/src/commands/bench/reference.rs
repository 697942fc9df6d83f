//! The reference points measured in the same run as the pipeline: one
//! iceoryx2 hop alone (a publisher and an event-driven subscriber in two
//! threads, through the same `dimrad-ipc` ports the services use), and the
//! same hop over a copying transport (a Unix domain socket carrying the
//! same number of bytes, the receiver blocked in `read`).
//!
//! Both measure what the pipeline's trace measures for a hop: from the
//! publisher's stamp just before sending to the subscriber taking the
//! frame after its wake-up.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::Context;
use dimrad_ipc::payload::Payload;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::{Ipc, IpcSettings};

use super::stats::LatencyHistogram;

/// How a reference stream is sent.
#[derive(Debug, Clone, Copy)]
pub struct HopSchedule {
    /// Frames sent.
    pub frames: u64,
    /// Time between two frames.
    pub interval: Duration,
}

impl HopSchedule {
    /// Sleeps until frame `index` is due (a late frame goes at once).
    fn wait_for(&self, start: Instant, index: u64) {
        let due = start + self.interval * index as u32;
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// The latencies of one reference stream and the frames that never arrived.
#[derive(Debug, Clone)]
pub struct HopMeasurement {
    /// Publisher stamp → subscriber receive.
    pub latency: LatencyHistogram,
    /// Frames sent but not received.
    pub frames_lost: u64,
}

/// How long the receiver waits for stragglers after the last frame.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(1);

/// One iceoryx2 hop of payload `T` (service `{prefix}/{T::TOPIC}` of
/// `settings`, which must be the bench's own prefix): `fill` writes each
/// frame into the loaned sample as a reader would.
pub fn iceoryx2_hop<T: Payload>(
    settings: &IpcSettings,
    schedule: HopSchedule,
    mut fill: impl FnMut(&mut T),
) -> anyhow::Result<HopMeasurement> {
    let sender_done = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel::<()>();
    let receiver = {
        let settings = settings.clone();
        let sender_done = Arc::clone(&sender_done);
        std::thread::Builder::new()
            .name("ref-iceoryx2-rx".into())
            .spawn(move || -> anyhow::Result<(LatencyHistogram, u64)> {
                let ipc = Ipc::open(&settings, "bench-reference-subscriber")?;
                let subscriber = ipc.subscriber::<T>()?;
                let mut latency = LatencyHistogram::new();
                let mut received = 0u64;
                let _ = ready_tx.send(());
                let mut idle_since: Option<Instant> = None;
                while received < schedule.frames {
                    subscriber.wait(Duration::from_millis(100))?;
                    let mut got_one = false;
                    while let Some(frame) = subscriber.receive()? {
                        if let Some(sent_ns) = frame.header().trace.get_ns(Stage::ReaderPublish) {
                            latency.record_ns(frame.received_ns().saturating_sub(sent_ns));
                        }
                        received += 1;
                        got_one = true;
                    }
                    if got_one || !sender_done.load(Ordering::Relaxed) {
                        idle_since = None;
                    } else if idle_since.get_or_insert_with(Instant::now).elapsed() > DRAIN_TIMEOUT
                    {
                        break;
                    }
                }
                Ok((latency, received))
            })
            .context("cannot start the reference subscriber thread")?
    };
    let result = (|| -> anyhow::Result<()> {
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .context("the reference subscriber did not start")?;
        let ipc = Ipc::open(settings, "bench-reference-publisher")?;
        let mut publisher = ipc.publisher::<T>(Stage::ReaderPublish)?;
        let start = Instant::now();
        for index in 0..schedule.frames {
            schedule.wait_for(start, index);
            publisher.publish(|frame| {
                frame.header_mut().frame_index = index;
                frame.header_mut().t_ns = monotonic_ns();
                fill(frame);
            })?;
        }
        Ok(())
    })();
    sender_done.store(true, Ordering::Relaxed);
    let joined = receiver
        .join()
        .map_err(|_| anyhow::anyhow!("the reference subscriber panicked"))?;
    result?;
    let (latency, received) = joined?;
    Ok(HopMeasurement {
        latency,
        frames_lost: schedule.frames.saturating_sub(received),
    })
}

/// The same hop over a Unix domain socket: `frame_bytes` per frame (at
/// least 8: the send stamp travels in the first 8 bytes), copied into the
/// kernel by the sender and out of it by the receiver.
pub fn unix_socket_hop(
    frame_bytes: usize,
    schedule: HopSchedule,
) -> anyhow::Result<HopMeasurement> {
    let frame_bytes = frame_bytes.max(8);
    let (mut tx, mut rx) = UnixStream::pair().context("cannot create a Unix socket pair")?;
    let receiver = std::thread::Builder::new()
        .name("ref-uds-rx".into())
        .spawn(move || -> std::io::Result<(LatencyHistogram, u64)> {
            let mut latency = LatencyHistogram::new();
            let mut frame = vec![0u8; frame_bytes];
            let mut received = 0u64;
            while received < schedule.frames {
                match rx.read_exact(&mut frame) {
                    Ok(()) => {}
                    Err(error) if error.kind() == std::io::ErrorKind::UnexpectedEof => break,
                    Err(error) => return Err(error),
                }
                let received_ns = monotonic_ns();
                let mut stamp = [0u8; 8];
                stamp.copy_from_slice(&frame[..8]);
                latency.record_ns(received_ns.saturating_sub(u64::from_ne_bytes(stamp)));
                received += 1;
            }
            Ok((latency, received))
        })
        .context("cannot start the reference socket reader")?;
    let mut frame = vec![0x5au8; frame_bytes];
    let start = Instant::now();
    let mut sent = Ok(());
    for index in 0..schedule.frames {
        schedule.wait_for(start, index);
        frame[..8].copy_from_slice(&monotonic_ns().to_ne_bytes());
        sent = tx.write_all(&frame);
        if sent.is_err() {
            break;
        }
    }
    drop(tx);
    let joined = receiver
        .join()
        .map_err(|_| anyhow::anyhow!("the reference socket reader panicked"))?;
    sent.context("writing to the Unix socket failed")?;
    let (latency, received) = joined.context("reading from the Unix socket failed")?;
    Ok(HopMeasurement {
        latency,
        frames_lost: schedule.frames.saturating_sub(received),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_socket_hop_delivers_every_frame() {
        let schedule = HopSchedule {
            frames: 20,
            interval: Duration::from_micros(200),
        };
        let measured = unix_socket_hop(36_944, schedule).unwrap();
        assert_eq!(measured.frames_lost, 0);
        assert_eq!(measured.latency.stats().count, 20);
    }
}
