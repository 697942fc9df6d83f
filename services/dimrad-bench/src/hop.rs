//! The reference streams both ends agree on: which stream
//! ([`ReferenceHop`]), when its frames are due ([`HopSchedule`]) and how a
//! pipeline payload is written for one ([`ReferencePayload`]).

use std::time::Duration;

use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::{ImuSample, IqSample, Payload, RadarCubeFrame};
use dimrad_ipc::trace::monotonic_ns;
use dimrad_runtime::realtime::RealtimeService;

/// How a reference stream is sent.
#[derive(Debug, Clone, Copy)]
pub struct HopSchedule {
    /// Frames sent.
    pub frames: u64,
    /// Time between two frames.
    pub interval: Duration,
    /// When frame 0 is due, CLOCK_MONOTONIC ns (None: shortly after both
    /// ends are ready, fixed by the sender).
    pub start_ns: Option<u64>,
}

/// Time the receiver gets, after the sender said it is ready, before a
/// stream's first frame (the message crosses a pipe and two threads).
const START_MARGIN: Duration = Duration::from_millis(50);

impl HopSchedule {
    /// `frames` frames every `interval`, the first shortly after both ends
    /// of the stream are ready.
    pub fn when_ready(frames: u64, interval: Duration) -> Self {
        Self {
            frames,
            interval,
            start_ns: None,
        }
    }

    /// When frame 0 is due (`START_MARGIN` from now if open).
    pub fn start_ns_or_soon(&self) -> u64 {
        self.start_ns
            .unwrap_or_else(|| monotonic_ns() + START_MARGIN.as_nanos() as u64)
    }

    /// This schedule with its start fixed.
    pub fn started(self) -> Self {
        Self {
            start_ns: Some(self.start_ns_or_soon()),
            ..self
        }
    }

    /// When frame `index` is due, CLOCK_MONOTONIC ns.
    pub fn due_ns(&self, index: u64) -> u64 {
        let start_ns = self.start_ns.unwrap_or_else(monotonic_ns);
        start_ns + self.interval.as_nanos() as u64 * index
    }

    /// When the last frame is due, CLOCK_MONOTONIC ns.
    pub fn end_ns(&self) -> u64 {
        self.due_ns(self.frames.saturating_sub(1))
    }

    /// Sleeps until frame `index` is due (a late frame goes at once).
    pub fn wait_for(&self, index: u64) {
        let due_ns = self.due_ns(index);
        let now_ns = monotonic_ns();
        if due_ns > now_ns {
            std::thread::sleep(Duration::from_nanos(due_ns - now_ns));
        }
    }
}

/// Which reference stream a peer sends (the `--hop` of
/// `dimrad bench reference-peer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceHop {
    /// `RadarCubeFrame` over iceoryx2.
    Iceoryx2Cube,
    /// `ImuSample` over iceoryx2.
    Iceoryx2Imu,
    /// `StairEvent` over iceoryx2.
    Iceoryx2Event,
    /// `--frame-bytes` bytes per frame over a Unix domain socket.
    UnixSocket,
}

impl ReferenceHop {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Iceoryx2Cube => "iceoryx2-cube",
            Self::Iceoryx2Imu => "iceoryx2-imu",
            Self::Iceoryx2Event => "iceoryx2-event",
            Self::UnixSocket => "unix-socket",
        }
    }

    /// The service whose real-time set-up the peer of this stream makes:
    /// the one that sends the stream in the pipeline (the radar reader the
    /// cubes, the IMU reader the IMU samples, the DSP worker the events).
    /// The Unix-socket stream, the copying counterpart of the cube hop,
    /// takes the radar reader's as well.
    pub fn stands_in_for(self) -> RealtimeService {
        match self {
            Self::Iceoryx2Cube | Self::UnixSocket => RealtimeService::RadarReader,
            Self::Iceoryx2Imu => RealtimeService::ImuReader,
            Self::Iceoryx2Event => RealtimeService::DspWorker,
        }
    }
}

/// A payload of the pipeline sent on a reference iceoryx2 stream, written
/// in place as the pipeline's publisher of it writes it.
pub trait ReferencePayload: Payload {
    /// The stream that carries it.
    const HOP: ReferenceHop;

    /// Writes the payload into a loaned sample (`cube_samples`: the used
    /// samples of a radar cube).
    fn fill(&mut self, cube_samples: usize);
}

impl ReferencePayload for RadarCubeFrame {
    const HOP: ReferenceHop = ReferenceHop::Iceoryx2Cube;

    fn fill(&mut self, cube_samples: usize) {
        let used = cube_samples.min(self.samples.len());
        self.samples[..used].fill(IqSample { re: 1, im: -1 });
    }
}

impl ReferencePayload for ImuSample {
    const HOP: ReferenceHop = ReferenceHop::Iceoryx2Imu;

    fn fill(&mut self, _cube_samples: usize) {
        self.accel_mps2 = [0.0, 0.0, 9.81];
        self.gyro_radps = [0.0; 3];
    }
}

impl ReferencePayload for StairEvent {
    const HOP: ReferenceHop = ReferenceHop::Iceoryx2Event;

    fn fill(&mut self, _cube_samples: usize) {}
}

/// The send stamp travels in the first 8 bytes of a socket frame.
pub const STAMP_BYTES: usize = 8;
