//! Recording the running system (`dimrad record`): a consumer that writes
//! what the sensors saw, and the events the system gave, as a recording
//! directory (docs/recording.md).
//!
//! Two threads. The receiving thread (the per-frame path) waits on the raw
//! cubes, the IMU samples and the stair events, copies each into a buffer
//! reserved at start-up and hands it over a bounded queue; it never
//! formats, allocates or touches a file. The writer thread turns them into
//! `adc_data.bin`, `imu.csv` and `events.jsonl`
//! ([`dimrad_recording::writer::RecordingWriter`]). When the writer falls
//! behind, the receiving thread drops (and counts) what does not fit; the
//! system never waits for the recorder (iceoryx2's safe overflow).
//!
//! A recording starts at the frame whose DSP-worker state it holds: begun
//! at any moment of a run, it replays to the live events.
//!
//! - [`Recorder`]: the subscriptions, then [`Recorder::record`].
//! - [`RecorderSummary`]: what a run counted (`recorder.json`).
//! - [`RecordError`]: why it failed.

mod error;
mod start;
mod summary;
mod writer;

use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, TrySendError};
use std::time::{Duration, Instant};

use alloc_counter::allocations_on_this_thread;
use dimrad_client::StairEvents;
use dimrad_core::dca1000::{RawCube, RawFrameLayout};
use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{as_complex, ImuSample, RadarCubeFrame};
use dimrad_ipc::port::FrameSubscriber;
use dimrad_ipc::worker_state::{WorkerStateRequest, WorkerStateSnapshot};
use dimrad_ipc::Ipc;
use dimrad_recording::writer::RecordingWriter;
use dimrad_recording::RecordingMeta;
use iceoryx2::prelude::{ipc, CallbackProgression, SignalHandlingMode, WaitSetBuilder};

pub use error::RecordError;
use start::StateRequester;
pub use summary::RecorderSummary;
use writer::{spawn_writer, Item};

/// Frames received before the receiving thread's allocations are counted
/// (the first receives map shared memory).
const WARMUP_FRAMES: u64 = 2;

/// What to write: the directory (existing and empty) and its fixed files.
#[derive(Debug, Clone)]
pub struct RecordingPlan {
    /// The recording directory.
    pub dir: PathBuf,
    /// The radar configuration in use, as text (`radar.cfg`).
    pub radar_cfg_text: String,
    /// `meta.toml`.
    pub meta: RecordingMeta,
    /// The raw frame layout of that configuration.
    pub layout: RawFrameLayout,
}

/// How to record.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Radar frames the writer may be behind before frames are dropped.
    pub queue_frames: usize,
    /// How long to wait for the worker's state after the first request.
    pub state_timeout: Duration,
    /// Stop after this long (otherwise when `stop` says so).
    pub duration: Option<Duration>,
    /// The line of `events.jsonl` for an event.
    pub event_line: fn(&StairEvent) -> String,
}

/// The recorder's subscriptions to a running system.
#[derive(Debug)]
pub struct Recorder {
    cubes: FrameSubscriber<RadarCubeFrame>,
    imu: FrameSubscriber<ImuSample>,
    events: StairEvents,
    snapshots: FrameSubscriber<WorkerStateSnapshot>,
    requester: StateRequester,
    request_service: String,
}

impl Recorder {
    /// Subscribes to the raw cubes, IMU samples, stair events and worker
    /// states of the deployment of `ipc`, and opens the state requests.
    pub fn open(ipc: &Ipc) -> Result<Self, RecordError> {
        Ok(Self {
            cubes: ipc.subscriber::<RadarCubeFrame>()?,
            imu: ipc.subscriber::<ImuSample>()?,
            events: StairEvents::with_node(ipc)?,
            snapshots: ipc.subscriber::<WorkerStateSnapshot>()?,
            requester: StateRequester::new(ipc)?,
            request_service: ipc.service_name::<WorkerStateRequest>(),
        })
    }

    /// Records into `plan.dir` until `stop` says so, the duration is over
    /// or the writer fails; returns the counters once the files are closed.
    pub fn record(
        mut self,
        plan: &RecordingPlan,
        options: &RecorderOptions,
        stop: &dyn Fn() -> bool,
    ) -> Result<RecorderSummary, RecordError> {
        let writer =
            RecordingWriter::create(&plan.dir, &plan.radar_cfg_text, &plan.meta, plan.layout)?;
        // Every buffer the per-frame path uses is reserved here.
        let queue_frames = options.queue_frames;
        let (free_tx, free_rx) = sync_channel::<RawCube>(queue_frames);
        for _ in 0..queue_frames {
            // The channel holds queue_frames cubes: never full here.
            let _ = free_tx.try_send(RawCube::new(plan.layout));
        }
        // Room for every reserved cube plus 2 s of IMU (200 Hz) and events.
        let (items_tx, items_rx) = sync_channel::<Item>(queue_frames + 400 + 20);
        let writing = spawn_writer(
            writer,
            items_rx,
            free_tx.clone(),
            queue_frames,
            options.event_line,
        )?;

        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|source| RecordError::WaitSetCreate { source })?;
        let attach = |listener| {
            waitset
                .attach_notification(listener)
                .map_err(|source| RecordError::WaitSetAttach { source })
        };
        let _cube_guard = attach(self.cubes.wake_source())?;
        let _imu_guard = attach(self.imu.wake_source())?;
        let _event_guard = attach(self.events.wake_source())?;
        let _snapshot_guard = attach(self.snapshots.wake_source())?;
        self.requester.request()?;

        let mut summary = RecorderSummary::default();
        let start = Instant::now();
        let mut writer_gone = false;
        let mut frames_received = 0u64;
        let mut no_state = false;
        while !stop()
            && !writer_gone
            && options
                .duration
                .is_none_or(|duration| start.elapsed() < duration)
        {
            if self.requester.timed_out(options.state_timeout) {
                no_state = true;
                break;
            }
            waitset
                .wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Continue,
                    Duration::from_millis(100),
                )
                .map_err(|source| RecordError::Wait { source })?;
            let turn_start = allocations_on_this_thread();
            let counted = frames_received >= WARMUP_FRAMES;
            self.cubes.clear_wakeups()?;
            self.imu.clear_wakeups()?;
            while let Some(frame) = self.cubes.receive()? {
                frames_received += 1;
                self.requester.frame_received(frame.header.frame_index);
                if frame.layout() != Some(plan.layout) {
                    summary.frames_of_another_layout += 1;
                    continue;
                }
                let Ok(mut cube) = free_rx.try_recv() else {
                    summary.frames_dropped_by_recorder += 1;
                    continue;
                };
                cube.as_mut_slice()
                    .copy_from_slice(as_complex(frame.samples()));
                let item = Item::Frame {
                    index: frame.header.frame_index,
                    cube,
                };
                match items_tx.try_send(item) {
                    Ok(()) => {}
                    Err(TrySendError::Full(Item::Frame { cube, .. })) => {
                        summary.frames_dropped_by_recorder += 1;
                        let _ = free_tx.try_send(cube);
                    }
                    Err(_) => writer_gone = true,
                }
            }
            while let Some(sample) = self.imu.receive()? {
                self.requester.imu_received(sample.header.frame_index);
                let item = Item::Imu {
                    index: sample.header.frame_index,
                    t_ns: sample.header.t_ns,
                    accel_mps2: sample.accel_mps2,
                    gyro_radps: sample.gyro_radps,
                };
                match items_tx.try_send(item) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => summary.imu_samples_dropped_by_recorder += 1,
                    Err(TrySendError::Disconnected(_)) => writer_gone = true,
                }
            }
            while let Some(event) = self.events.try_receive()? {
                match items_tx.try_send(Item::Event(event)) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => summary.events_dropped_by_recorder += 1,
                    Err(TrySendError::Disconnected(_)) => writer_gone = true,
                }
            }
            while let Some(snapshot) = self.snapshots.receive()? {
                if let Some(start) = self.requester.consider(&snapshot)? {
                    // Once per recording, and never lost: the writer takes
                    // it at once.
                    if items_tx.send(Item::Start(start)).is_err() {
                        writer_gone = true;
                    }
                }
            }
            if counted {
                summary.steady_state_allocations += allocations_on_this_thread() - turn_start;
            }
        }
        drop(items_tx);
        let written = writing.join().map_err(|_| RecordError::WriterPanicked)??;
        summary.state_requests = self.requester.requests_sent;
        if no_state {
            return Err(RecordError::NoState {
                timeout_s: options.state_timeout.as_secs_f64(),
                requests: self.requester.requests_sent,
                service: self.request_service,
            });
        }
        summary.first_frame_index = written.first_frame_index;
        summary.frames_before_first_frame = written.frames_before_first_frame;
        summary.frames_recorded = written.counts.frames;
        summary.frames_zero_filled = written.counts.filler_frames;
        summary.frames_lost_in_transport = self.cubes.frames_lost();
        summary.imu_samples_recorded = written.counts.imu_samples;
        summary.imu_samples_before_first_frame = written.imu_before_first_frame;
        summary.imu_samples_lost_in_transport = self.imu.frames_lost();
        summary.events_recorded = written.counts.event_lines;
        summary.events_lost_in_transport = self.events.events_lost();
        Ok(summary)
    }
}
