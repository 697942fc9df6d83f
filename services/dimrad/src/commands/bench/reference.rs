//! The reference points measured in the same run as the pipeline: one
//! iceoryx2 hop alone (a publisher and an event-driven subscriber in two
//! threads, through the same `dimrad-ipc` ports the services use), and the
//! same hop over a copying transport (a Unix domain socket carrying the
//! same number of bytes, the receiver blocked in `read`).
//!
//! Both measure what the pipeline's trace measures for a hop: from the
//! publisher's stamp just before sending to the subscriber taking the
//! frame after its wake-up.
//!
//! The iceoryx2 streams run either alone at 1 kHz (the probe of issue 8)
//! or paced like the pipeline ([`PacedReferences`]: at the radar's frame
//! period, during the real-rate run, between its frames), their receivers
//! waiting as the pipeline's do ([`ReceiverWait`]).

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::Context;
use dimrad_ipc::payload::Payload;
use dimrad_ipc::port::FrameSubscriber;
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
    /// When frame 0 is due (None: shortly after both ends are ready).
    pub start: Option<Instant>,
}

/// Time the receiver gets to subscribe before a stream's first frame.
const START_MARGIN: Duration = Duration::from_millis(20);

impl HopSchedule {
    /// `frames` frames every `interval`, the first shortly after both ends
    /// of the stream are ready.
    pub fn when_ready(frames: u64, interval: Duration) -> Self {
        Self {
            frames,
            interval,
            start: None,
        }
    }

    /// This schedule with its start fixed (`START_MARGIN` from now if open).
    fn started(self) -> Self {
        Self {
            start: Some(self.start.unwrap_or_else(|| Instant::now() + START_MARGIN)),
            ..self
        }
    }

    /// When frame `index` is due.
    fn due(&self, index: u64) -> Instant {
        self.start.unwrap_or_else(Instant::now) + self.interval * index as u32
    }

    /// Sleeps until frame `index` is due (a late frame goes at once).
    fn wait_for(&self, index: u64) {
        let due = self.due(index);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// How a reference receiver waits for its next frame: as the pipeline's
/// receiver of that hop does (the DSP worker's `wait_strategy` for the
/// cube and IMU hops, a plain event wait for the consumer's event hop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReceiverWait {
    /// Block on the listener until the publisher's event.
    Event,
    /// After each frame poll for up to `spin`, then block.
    SpinThenBlock {
        /// The longest poll.
        spin: Duration,
    },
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
        let spin = Duration::from_micros(settings.spin_us);
        match settings.wait_strategy {
            // A reference receiver waits on its listener alone anyway.
            dsp_worker::WaitStrategy::Event | dsp_worker::WaitStrategy::RadarEvent => Self::Event,
            dsp_worker::WaitStrategy::SpinThenBlock => Self::SpinThenBlock { spin },
            dsp_worker::WaitStrategy::TimeTriggered => Self::TimeTriggered {
                wake_before: Duration::from_micros(settings.wake_before_us),
                spin,
            },
        }
    }
}

/// The longest a reference receiver blocks before it looks again.
const RECEIVER_POLL: Duration = Duration::from_millis(100);

/// Polls until a frame is queued (true) or `until` (false).
fn poll_until<T: Payload>(subscriber: &FrameSubscriber<T>, until: Instant) -> anyhow::Result<bool> {
    loop {
        if subscriber.has_frames()? {
            return Ok(true);
        }
        if Instant::now() >= until {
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
        ReceiverWait::SpinThenBlock { spin } => {
            if poll_until(subscriber, Instant::now() + spin)? {
                return Ok(());
            }
        }
        ReceiverWait::TimeTriggered { wake_before, spin } => {
            let due = schedule.due(next);
            let wake_at = due.checked_sub(wake_before).unwrap_or(due);
            let now = Instant::now();
            if wake_at > now {
                subscriber.wait((wake_at - now).min(RECEIVER_POLL))?;
            }
            if Instant::now() >= wake_at && poll_until(subscriber, due + spin)? {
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
}

/// How long the receiver waits for stragglers after the last frame.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(1);

/// One iceoryx2 hop of payload `T` (service `{prefix}/{T::TOPIC}` of
/// `settings`, which must be the bench's own prefix): `fill` writes each
/// frame into the loaned sample as a reader would; the receiver waits as
/// `wait` says.
pub fn iceoryx2_hop<T: Payload>(
    settings: &IpcSettings,
    schedule: HopSchedule,
    wait: ReceiverWait,
    mut fill: impl FnMut(&mut T),
) -> anyhow::Result<HopMeasurement> {
    let sender_done = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel::<()>();
    let (start_tx, start_rx) = mpsc::channel::<HopSchedule>();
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
                let schedule = start_rx
                    .recv()
                    .context("the reference publisher did not start")?;
                let mut idle_since: Option<Instant> = None;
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
        let schedule = schedule.started();
        let _ = start_tx.send(schedule);
        for index in 0..schedule.frames {
            schedule.wait_for(index);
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

/// The pipeline's three iceoryx2 hops alone (the radar cube to the
/// worker, an IMU sample to the worker, a stair event to a consumer),
/// with the pipeline's payloads and receivers' waits, sent at the radar's
/// frame period while the real-rate pipeline runs: every stream in its
/// own service, its frames half a period after the pipeline's and 2.5 ms
/// off the IMU's 5 ms grid, 0.1 period apart from each other, so that a
/// reference frame and a pipeline frame do not meet, while both wake
/// processes that slept as long, on the same machine at the same time.
pub struct PacedReferences {
    streams: Vec<std::thread::JoinHandle<anyhow::Result<HopMeasurement>>>,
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
    /// the pipeline's first frame having been published at `first_frame`.
    pub fn start(
        settings: &IpcSettings,
        frames: u64,
        period: Duration,
        first_frame: Instant,
        worker_wait: ReceiverWait,
        cube_samples: usize,
    ) -> anyhow::Result<Self> {
        use dimrad_ipc::events::StairEvent;
        use dimrad_ipc::payload::{ImuSample, IqSample, RadarCubeFrame};
        let schedule = |stream: u32| HopSchedule {
            frames,
            interval: period,
            start: Some(first_frame + period / 2 + PACED_OFFSET_IMU_GRID + period / 10 * stream),
        };
        let spawn = |name: &str,
                     run: Box<dyn FnOnce() -> anyhow::Result<HopMeasurement> + Send>|
         -> anyhow::Result<_> {
            std::thread::Builder::new()
                .name(name.into())
                .spawn(run)
                .with_context(|| format!("cannot start the {name} thread"))
        };
        let cube = {
            let (settings, schedule) = (settings.clone(), schedule(0));
            spawn(
                "paced-cube",
                Box::new(move || {
                    iceoryx2_hop::<RadarCubeFrame>(&settings, schedule, worker_wait, |frame| {
                        frame.samples[..cube_samples].fill(IqSample { re: 1, im: -1 });
                    })
                }),
            )?
        };
        let imu = {
            let (settings, schedule) = (settings.clone(), schedule(1));
            spawn(
                "paced-imu",
                Box::new(move || {
                    iceoryx2_hop::<ImuSample>(&settings, schedule, worker_wait, |sample| {
                        sample.accel_mps2 = [0.0, 0.0, 9.81];
                        sample.gyro_radps = [0.0; 3];
                    })
                }),
            )?
        };
        let event = {
            let (settings, schedule) = (settings.clone(), schedule(2));
            spawn(
                "paced-event",
                Box::new(move || {
                    iceoryx2_hop::<StairEvent>(&settings, schedule, ReceiverWait::Event, |_| {})
                }),
            )?
        };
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
    let mut sent = Ok(());
    let schedule = schedule.started();
    for index in 0..schedule.frames {
        schedule.wait_for(index);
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
        let schedule = HopSchedule::when_ready(20, Duration::from_micros(200));
        let measured = unix_socket_hop(36_944, schedule).unwrap();
        assert_eq!(measured.frames_lost, 0);
        assert_eq!(measured.latency.stats().count, 20);
    }
}
