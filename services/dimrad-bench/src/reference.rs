//! The receiving ends of the reference points measured in the same run as
//! the pipeline: one iceoryx2 hop alone (through the same `dimrad-ipc`
//! ports the services use), and the same hop over a copying transport (a
//! Unix domain socket carrying the same number of bytes, the receiver
//! blocked in `read`).
//!
//! Like the pipeline's hops, every reference hop runs between two
//! processes: the bench receives and measures here ([`iceoryx2_hop`],
//! [`unix_socket_hop`]), a peer process it starts for the stream
//! ([`crate::peer`]) sends ([`crate::hop_sender`]).
//!
//! Both measure what the pipeline's trace measures for a hop: from the
//! publisher's stamp just before sending to the subscriber taking the
//! frame after its wake-up, both on CLOCK_MONOTONIC, which is one clock for
//! every process of the machine.
//!
//! The iceoryx2 streams run either alone at 1 kHz (a raw hop's cost)
//! or paced like the pipeline ([`PacedReferences`]: at the radar's frame
//! period, during the real-rate run, between its frames), their receivers
//! waiting as the pipeline's do ([`ReceiverWait`]).

use std::io::Read;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use anyhow::Context;
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{ImuSample, Payload, RadarCubeFrame};
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::trace::{monotonic_ns, Stage};
use dimrad_ipc::Ipc;
use dimrad_runtime::realtime::RealtimeService;

use crate::hop::{HopSchedule, ReferenceHop, ReferencePayload, STAMP_BYTES};
use crate::peer::{Peer, PeerLauncher};
use crate::receiving_end::set_up_receiver;
use dimrad_runtime::latency::LatencyHistogram;

/// How a reference receiver waits for its next frame: as the pipeline's
/// receiver of that hop does (the DSP worker's `wait_strategy` for the
/// cube and IMU hops, a plain event wait for the consumer's event hop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReceiverWait {
    /// Block on the listener until the publisher's event.
    Event,
    /// Block until `wake_before` before the next frame is due, poll until
    /// `spin` after it, then block.
    TimeTriggered {
        /// How early to wake.
        wake_before: Duration,
        /// How long to poll past the due time.
        spin: Duration,
    },
}

impl ReceiverWait {
    /// The wait of the DSP worker with `settings`.
    pub fn of_worker(settings: &dsp_worker::DspWorkerSettings) -> Self {
        match settings.wait_strategy {
            dsp_worker::WaitStrategy::Event => Self::Event,
            dsp_worker::WaitStrategy::TimeTriggered => Self::TimeTriggered {
                wake_before: Duration::from_micros(settings.wake_before_us),
                spin: Duration::from_micros(settings.spin_us),
            },
        }
    }
}

/// The longest a reference receiver blocks before it looks again.
const RECEIVER_POLL: Duration = Duration::from_millis(100);

/// Polls until a frame is queued (true) or `until_ns` (false).
fn poll_until<T: Payload>(subscriber: &FrameSubscriber<T>, until_ns: u64) -> anyhow::Result<bool> {
    loop {
        if subscriber.has_frames()? {
            return Ok(true);
        }
        if monotonic_ns() >= until_ns {
            return Ok(false);
        }
        core::hint::spin_loop();
    }
}

/// Waits for frame `next` of `schedule` as `wait` says.
fn wait_for_frame<T: Payload>(
    subscriber: &FrameSubscriber<T>,
    wait: ReceiverWait,
    schedule: &HopSchedule,
    next: u64,
) -> anyhow::Result<()> {
    match wait {
        ReceiverWait::Event => {}
        ReceiverWait::TimeTriggered { wake_before, spin } => {
            let due_ns = schedule.due_ns(next);
            let wake_at_ns = due_ns.saturating_sub(wake_before.as_nanos() as u64);
            let now_ns = monotonic_ns();
            if wake_at_ns > now_ns {
                subscriber.wait(Duration::from_nanos(wake_at_ns - now_ns).min(RECEIVER_POLL))?;
            }
            if monotonic_ns() >= wake_at_ns
                && poll_until(subscriber, due_ns + spin.as_nanos() as u64)?
            {
                return Ok(());
            }
        }
    }
    if !subscriber.has_frames()? {
        subscriber.wait(RECEIVER_POLL)?;
    }
    Ok(())
}

/// The latencies of one reference stream and the frames that never arrived.
#[derive(Debug, Clone)]
pub struct HopMeasurement {
    /// Publisher stamp → subscriber receive.
    pub latency: LatencyHistogram,
    /// Frames sent but not received.
    pub frames_lost: u64,
    /// The peer process that sent the stream.
    pub sender_pid: u32,
}

impl HopMeasurement {
    /// The stream's figures once `peer`, its sender, has ended: what it
    /// sent and `received` did not see is lost.
    fn after(peer: Peer, latency: LatencyHistogram, received: u64) -> anyhow::Result<Self> {
        let sender_pid = peer.pid();
        let sent = peer.finish(PEER_END_MARGIN)?;
        Ok(Self {
            latency,
            frames_lost: sent.saturating_sub(received),
            sender_pid,
        })
    }
}

/// How long the receiver waits for stragglers after the sender ended.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(1);
/// How long a peer may take to start and say it is ready.
const PEER_START_TIMEOUT: Duration = Duration::from_secs(20);
/// How long past its last frame's due time a stream may take to end
/// before the bench gives up on it and kills the peer.
const PEER_END_MARGIN: Duration = Duration::from_secs(10);

/// The receiver's half of an iceoryx2 reference stream of `T`, in this
/// process: subscribes, starts the peer that publishes `schedule` and
/// receives until every frame came, the peer ended (and stragglers had
/// [`DRAIN_TIMEOUT`]) or the stream is [`PEER_END_MARGIN`] past its end
/// (an error; the peer is killed). The receiver waits as `wait` says.
pub fn iceoryx2_hop<T: ReferencePayload>(
    peers: &PeerLauncher,
    schedule: HopSchedule,
    wait: ReceiverWait,
) -> anyhow::Result<HopMeasurement> {
    let ipc = Ipc::open(peers.settings(), "bench-reference-subscriber")?;
    let subscriber = ipc.subscriber::<T>()?;
    let mut peer = peers.spawn(T::HOP, &schedule, None)?;
    let schedule = HopSchedule {
        start_ns: Some(peer.ready(PEER_START_TIMEOUT)?),
        ..schedule
    };
    let give_up_ns = schedule.end_ns() + PEER_END_MARGIN.as_nanos() as u64;
    let mut latency = LatencyHistogram::new();
    let mut received = 0u64;
    let mut idle_since_ns: Option<u64> = None;
    let mut next = 0;
    while received < schedule.frames {
        wait_for_frame(&subscriber, wait, &schedule, next)?;
        subscriber.clear_wakeups()?;
        let mut got_one = false;
        while let Some(frame) = subscriber.receive()? {
            next = frame.header().frame_index + 1;
            if let Some(sent_ns) = frame.header().trace.get_ns(Stage::ReaderPublish) {
                latency.record_ns(frame.received_ns().saturating_sub(sent_ns));
            }
            received += 1;
            got_one = true;
        }
        if got_one {
            idle_since_ns = None;
            continue;
        }
        let now_ns = monotonic_ns();
        if now_ns > give_up_ns {
            return Err(peer.failure(&format!(
                "received {received} of {} frames by {} s after the last was due",
                schedule.frames,
                PEER_END_MARGIN.as_secs()
            )));
        }
        if peer.has_exited()? {
            let since_ns = *idle_since_ns.get_or_insert(now_ns);
            if now_ns - since_ns > DRAIN_TIMEOUT.as_nanos() as u64 {
                break;
            }
        }
    }
    HopMeasurement::after(peer, latency, received)
}

/// The pipeline's three iceoryx2 hops alone (the radar cube to the
/// worker, an IMU sample to the worker, a stair event to a consumer),
/// with the pipeline's payloads and receivers' waits, sent at the radar's
/// frame period while the real-rate pipeline runs: every stream in its
/// own service, sent by its own peer process, its frames half a period
/// after the pipeline's and 2.5 ms off the IMU's 5 ms grid, 0.1 period
/// apart from each other, so that a reference frame and a pipeline frame
/// do not meet, while both wake processes that slept as long, on the same
/// machine at the same time.
pub struct PacedReferences {
    streams: Vec<std::thread::JoinHandle<anyhow::Result<HopMeasurement>>>,
}

/// Starts the thread `name` that measures one paced hop of `T`, set up as
/// `service`'s receiver and waiting as it does.
fn spawn_paced_hop<T: ReferencePayload>(
    name: &str,
    service: RealtimeService,
    peers: &PeerLauncher,
    schedule: HopSchedule,
    wait: ReceiverWait,
) -> anyhow::Result<std::thread::JoinHandle<anyhow::Result<HopMeasurement>>> {
    let peers = peers.clone();
    let thread_name = name.to_owned();
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            set_up_receiver(service, &thread_name, peers.document())?;
            iceoryx2_hop::<T>(&peers, schedule, wait)
        })
        .with_context(|| format!("cannot start the {name} thread"))
}

/// What [`PacedReferences`] measured.
#[derive(Debug, Clone)]
pub struct PacedHops {
    /// Radar cube frame, the worker's wait.
    pub cube: HopMeasurement,
    /// IMU sample, the worker's wait.
    pub imu: HopMeasurement,
    /// Stair event, a plain event wait (as the bench consumer).
    pub event: HopMeasurement,
}

/// Where the first paced reference frame goes after the pipeline's first
/// frame: half a period, off the IMU grid.
const PACED_OFFSET_IMU_GRID: Duration = Duration::from_micros(2_500);

impl PacedReferences {
    /// Starts the three streams of `frames` frames each, every `period`,
    /// the pipeline's first frame having been published at
    /// `first_frame_ns` (CLOCK_MONOTONIC).
    pub fn start(
        peers: &PeerLauncher,
        frames: u64,
        period: Duration,
        first_frame_ns: u64,
        worker_wait: ReceiverWait,
    ) -> anyhow::Result<Self> {
        let schedule = |stream: u32| {
            let offset = period / 2 + PACED_OFFSET_IMU_GRID + period / 10 * stream;
            HopSchedule {
                frames,
                interval: period,
                start_ns: Some(first_frame_ns + offset.as_nanos() as u64),
            }
        };
        // Each receiver makes the set-up of the pipeline's receiver of its
        // stream: the worker the cubes and IMU samples, the consumer the
        // events.
        let cube = spawn_paced_hop::<RadarCubeFrame>(
            "paced-cube",
            RealtimeService::DspWorker,
            peers,
            schedule(0),
            worker_wait,
        )?;
        let imu = spawn_paced_hop::<ImuSample>(
            "paced-imu",
            RealtimeService::DspWorker,
            peers,
            schedule(1),
            worker_wait,
        )?;
        let event = spawn_paced_hop::<StairEvent>(
            "paced-event",
            RealtimeService::ProsthesisController,
            peers,
            schedule(2),
            ReceiverWait::Event,
        )?;
        Ok(Self {
            streams: vec![cube, imu, event],
        })
    }

    /// Waits for the three streams to end.
    pub fn finish(self) -> anyhow::Result<PacedHops> {
        let mut measured = Vec::with_capacity(3);
        for stream in self.streams {
            measured.push(
                stream
                    .join()
                    .map_err(|_| anyhow::anyhow!("a paced reference stream panicked"))??,
            );
        }
        let [cube, imu, event]: [HopMeasurement; 3] = measured
            .try_into()
            .map_err(|_| anyhow::anyhow!("three paced streams expected"))?;
        Ok(PacedHops { cube, imu, event })
    }
}

/// Reads `frames` frames of `frame.len()` bytes from `stream` (which has a
/// read timeout) and records each one's latency, until the sender closes
/// its end; a stream still open at `give_up_ns` is an error.
fn receive_socket_frames(
    stream: &mut UnixStream,
    frame: &mut [u8],
    frames: u64,
    give_up_ns: u64,
) -> anyhow::Result<(LatencyHistogram, u64)> {
    let mut latency = LatencyHistogram::new();
    let mut received = 0u64;
    let mut filled = 0;
    while received < frames {
        match stream.read(&mut frame[filled..]) {
            // The sender closed its end.
            Ok(0) => break,
            Ok(read) => {
                filled += read;
                if filled == frame.len() {
                    let received_ns = monotonic_ns();
                    let mut stamp = [0u8; STAMP_BYTES];
                    stamp.copy_from_slice(&frame[..STAMP_BYTES]);
                    latency.record_ns(received_ns.saturating_sub(u64::from_ne_bytes(stamp)));
                    received += 1;
                    filled = 0;
                }
            }
            Err(error)
                if matches!(
                    error.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                anyhow::ensure!(
                    monotonic_ns() <= give_up_ns,
                    "received {received} of {frames} socket frames by {} s after the last was due",
                    PEER_END_MARGIN.as_secs()
                );
            }
            Err(error) => {
                return Err(error).context("cannot read from the reference Unix socket");
            }
        }
    }
    Ok((latency, received))
}

/// Socket files of this process get a number each.
static SOCKET_COUNTER: AtomicU32 = AtomicU32::new(0);

/// A listening Unix socket in the temporary directory, its file removed
/// when dropped.
struct SocketFile {
    path: PathBuf,
    listener: UnixListener,
}

impl SocketFile {
    fn bind() -> anyhow::Result<Self> {
        let path = std::env::temp_dir().join(format!(
            "dimrad-bench-{}-{}.sock",
            std::process::id(),
            SOCKET_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        // A file of a crashed earlier process with this pid.
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path)
            .with_context(|| format!("cannot listen on {}", path.display()))?;
        listener
            .set_nonblocking(true)
            .context("cannot make the reference socket listener non-blocking")?;
        Ok(Self { path, listener })
    }

    /// The peer's connection, or an error if it exits or takes `timeout`.
    fn accept(&self, peer: &mut Peer, timeout: Duration) -> anyhow::Result<UnixStream> {
        let give_up_ns = monotonic_ns() + timeout.as_nanos() as u64;
        loop {
            match self.listener.accept() {
                Ok((stream, _)) => return Ok(stream),
                Err(error) if error.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(error) => {
                    return Err(error)
                        .with_context(|| format!("cannot accept on {}", self.path.display()))
                }
            }
            if peer.has_exited()? || monotonic_ns() > give_up_ns {
                return Err(peer.failure(&format!(
                    "did not connect to {} within {} s",
                    self.path.display(),
                    timeout.as_secs()
                )));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl Drop for SocketFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The receiver's half of the same hop over a Unix domain socket, in this
/// process: `frame_bytes` per frame (at least 8), copied into the kernel
/// by the peer that sends `schedule` and out of it by this process,
/// blocked in `read`.
pub fn unix_socket_hop(
    peers: &PeerLauncher,
    frame_bytes: usize,
    schedule: HopSchedule,
) -> anyhow::Result<HopMeasurement> {
    let frame_bytes = frame_bytes.max(STAMP_BYTES);
    let socket = SocketFile::bind()?;
    let mut peer = peers.spawn(
        ReferenceHop::UnixSocket,
        &schedule,
        Some((&socket.path, frame_bytes)),
    )?;
    let mut stream = socket.accept(&mut peer, PEER_START_TIMEOUT)?;
    drop(socket);
    stream
        .set_nonblocking(false)
        .and_then(|()| stream.set_read_timeout(Some(RECEIVER_POLL)))
        .context("cannot set up the reference Unix socket")?;
    let schedule = HopSchedule {
        start_ns: Some(peer.ready(PEER_START_TIMEOUT)?),
        ..schedule
    };
    let give_up_ns = schedule.end_ns() + PEER_END_MARGIN.as_nanos() as u64;
    let mut frame = vec![0u8; frame_bytes];
    let received = receive_socket_frames(&mut stream, &mut frame, schedule.frames, give_up_ns);
    let (latency, received) = match received {
        Ok(received) => received,
        Err(error) => return Err(peer.failure(&format!("{error:#}"))),
    };
    HopMeasurement::after(peer, latency, received)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hop_sender::send_unix_socket;

    #[test]
    fn the_socket_halves_deliver_every_frame() {
        let (mut tx, mut rx) = UnixStream::pair().unwrap();
        rx.set_read_timeout(Some(RECEIVER_POLL)).unwrap();
        let schedule = HopSchedule::when_ready(20, Duration::from_micros(200));
        let sender = std::thread::spawn(move || {
            send_unix_socket(&mut tx, 36_944, schedule, &mut |_| Ok(())).unwrap()
        });
        let mut frame = vec![0u8; 36_944];
        let give_up_ns = monotonic_ns() + 10_000_000_000;
        let (latency, received) =
            receive_socket_frames(&mut rx, &mut frame, 20, give_up_ns).unwrap();
        assert_eq!(sender.join().unwrap(), 20);
        assert_eq!(received, 20);
        assert_eq!(latency.stats().count, 20);
    }

    #[test]
    fn a_schedule_is_due_on_the_monotonic_clock() {
        let schedule = HopSchedule {
            frames: 3,
            interval: Duration::from_millis(1),
            start_ns: Some(5_000),
        };
        assert_eq!(schedule.due_ns(2), 2_005_000);
        assert_eq!(schedule.end_ns(), 2_005_000);
    }
}
