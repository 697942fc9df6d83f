//! What a recording run counted (`recorder.json`).

use serde::Serialize;

/// The recorder's counters (`recorder.json`, and one JSON line on stdout).
#[derive(Debug, Default, Clone, PartialEq, Eq, Serialize)]
pub struct RecorderSummary {
    /// The live index of the recording's frame 0 (its worker state's).
    pub first_frame_index: Option<u64>,
    /// Requests for the worker's state sent until one could start the
    /// recording.
    pub state_requests: u64,
    /// Radar frames written with their data.
    pub frames_recorded: u64,
    /// Frames written zero-filled because the recorder never had them
    /// (lost in transport or dropped below); their times are kept.
    pub frames_zero_filled: u64,
    /// Frames the writer was too far behind for.
    pub frames_dropped_by_recorder: u64,
    /// Frames iceoryx2 overwrote before the recorder took them.
    pub frames_lost_in_transport: u64,
    /// Frames of another layout than radar.cfg's, not recorded.
    pub frames_of_another_layout: u64,
    /// IMU samples written to imu.csv.
    pub imu_samples_recorded: u64,
    /// Radar frames received before the recording's frame 0.
    pub frames_before_first_frame: u64,
    /// IMU samples the worker's chain had taken at frame 0, or taken
    /// before it (before t = 0).
    pub imu_samples_before_first_frame: u64,
    /// IMU samples the writer was too far behind for.
    pub imu_samples_dropped_by_recorder: u64,
    /// IMU samples lost in transport.
    pub imu_samples_lost_in_transport: u64,
    /// Event lines written to events.jsonl.
    pub events_recorded: u64,
    /// Events the writer was too far behind for.
    pub events_dropped_by_recorder: u64,
    /// Events lost in transport.
    pub events_lost_in_transport: u64,
    /// Heap allocations of the receiving thread between two waits, after
    /// the first frames (the WaitSet's own, outside our code, are not
    /// counted: docs/running.md). Counted only in a program whose global
    /// allocator is alloc-counter's.
    pub steady_state_allocations: u64,
}
