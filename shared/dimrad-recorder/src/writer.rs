//! The writer thread: what the receiving thread hands over ([`Item`]),
//! held until the recording's start is known, then written in order.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, SyncSender};
use std::thread::JoinHandle;

use dimrad_core::clock::seconds;
use dimrad_core::dca1000::RawCube;
use dimrad_core::imu::ImuSample as CoreImuSample;
use dimrad_ipc::events::StairEvent;
use dimrad_recording::writer::{RecordingWriter, WrittenCounts};

use crate::error::RecordError;
use crate::start::RecordingStart;

/// What the receiving thread hands to the writer.
// The items travel by value through a channel of fixed capacity: boxing the
// event to even out the variants would allocate once per frame.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Item {
    /// A raw cube in one of the reserved buffers.
    Frame {
        /// The reader's frame index.
        index: u64,
        /// The samples.
        cube: RawCube,
    },
    /// An IMU sample.
    Imu {
        /// The reader's sample index.
        index: u64,
        /// Sensor-clock time, ns.
        t_ns: u64,
        /// Specific force, m/s², sensor frame.
        accel_mps2: [f32; 3],
        /// Angular rate, rad/s, sensor frame.
        gyro_radps: [f32; 3],
    },
    /// A stair event of the running system.
    Event(StairEvent),
    /// Where the recording starts: the worker's state at its frame 0.
    Start(RecordingStart),
}

/// What the writer thread wrote.
pub(crate) struct Written {
    pub counts: WrittenCounts,
    pub first_frame_index: Option<u64>,
    pub frames_before_first_frame: u64,
    pub imu_before_first_frame: u64,
}

/// How the writer thread writes an event line.
pub(crate) type EventLine = fn(&StairEvent) -> String;

/// Radar frames the writer thread holds while the recording's start is
/// not known yet; older ones go back to the pool (they would precede it).
fn frames_held_before_start(queue_frames: usize) -> usize {
    (queue_frames / 2).max(1)
}

/// The writer thread: holds what arrives until the recording's start is
/// known, then writes every item from it on in order, returns the cubes to
/// the pool, and closes the files once the receiving thread hangs up.
pub(crate) fn spawn_writer(
    mut writer: RecordingWriter,
    items: Receiver<Item>,
    free: SyncSender<RawCube>,
    queue_frames: usize,
    event_line: EventLine,
) -> Result<JoinHandle<Result<Written, RecordError>>, RecordError> {
    std::thread::Builder::new()
        .name("recording-writer".into())
        .spawn(move || {
            let mut written = Written {
                counts: WrittenCounts::default(),
                first_frame_index: None,
                frames_before_first_frame: 0,
                imu_before_first_frame: 0,
            };
            let mut output = Output {
                writer: &mut writer,
                free: &free,
                event_line,
                written: &mut written,
            };
            let mut start: Option<RecordingStart> = None;
            let mut held: VecDeque<Item> = VecDeque::new();
            let mut held_frames = 0;
            for item in items {
                if let Item::Start(known) = item {
                    known.file.write(output.writer.dir())?;
                    output.writer.start_at(known.first_frame_index);
                    output.written.first_frame_index = Some(known.first_frame_index);
                    for item in held.drain(..) {
                        output.write_item(&known, item)?;
                    }
                    start = Some(known);
                    continue;
                }
                match &start {
                    Some(known) => output.write_item(known, item)?,
                    None => {
                        if matches!(item, Item::Frame { .. }) {
                            held_frames += 1;
                        }
                        held.push_back(item);
                        if held_frames > frames_held_before_start(queue_frames) {
                            let oldest = held
                                .iter()
                                .position(|item| matches!(item, Item::Frame { .. }));
                            if let Some(Item::Frame { cube, .. }) =
                                oldest.and_then(|at| held.remove(at))
                            {
                                let _ = free.try_send(cube);
                                held_frames -= 1;
                                output.written.frames_before_first_frame += 1;
                            }
                        }
                    }
                }
            }
            written.counts = writer.finish()?;
            Ok(written)
        })
        .map_err(|source| RecordError::SpawnWriter { source })
}

/// Where the writer thread's items go.
struct Output<'a> {
    writer: &'a mut RecordingWriter,
    free: &'a SyncSender<RawCube>,
    event_line: EventLine,
    written: &'a mut Written,
}

impl Output<'_> {
    /// Writes one item of a recording that starts at `start` (or counts
    /// why it is not part of it).
    fn write_item(&mut self, start: &RecordingStart, item: Item) -> Result<(), RecordError> {
        match item {
            Item::Frame { index, cube, .. } => {
                if start.keeps_frame(index) {
                    self.writer.write_frame(index, &cube)?;
                } else {
                    self.written.frames_before_first_frame += 1;
                }
                let _ = self.free.try_send(cube);
            }
            Item::Imu {
                index,
                t_ns,
                accel_mps2,
                gyro_radps,
            } => {
                if start.keeps_imu(index, t_ns) {
                    self.writer.write_imu(&CoreImuSample {
                        t_s: seconds(t_ns - start.first_frame_t_ns),
                        accel_mps2,
                        gyro_radps,
                    })?;
                } else {
                    self.written.imu_before_first_frame += 1;
                }
            }
            Item::Event(event) => {
                if start.keeps_frame(event.header.frame_index) {
                    self.writer.write_event_line(&(self.event_line)(&event))?;
                }
            }
            Item::Start(_) => {}
        }
        Ok(())
    }
}
