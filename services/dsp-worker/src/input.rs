//! The two kinds of radar frame the worker reads, turned into the chain's
//! inputs: a raw cube is read in place in shared memory, a point cloud is
//! converted into a buffer reserved at start-up. A frame that cannot be
//! read (incomplete, or of another profile than the worker's) is a
//! [`FrameFault`]: its event is a sensor fault, never an estimate.

use dimrad_core::dca1000::{RawCubeView, RawFrameLayout};
use dimrad_core::radar_config::{RadarConfig, RawLayoutError};
use dimrad_core::tlv::{DetectedPoint, UartFrame};
use dimrad_ipc::events::RadarFault;
use dimrad_ipc::payload::{as_complex, Payload, PointCloudFrame, RadarCubeFrame, MAX_POINTS};
use dimrad_pipeline::{FramePipeline, FrameResult};

/// A radar payload the worker can run through the chain.
pub(crate) trait RadarFrame: Payload {
    /// Memory reserved at start-up for the chain's input: the converted
    /// point cloud, or the worker's own cube layout.
    type Scratch;

    /// The scratch for frames of the radar configuration `radar`.
    fn scratch(radar: &RadarConfig) -> Result<Self::Scratch, RawLayoutError>;

    /// Why the frame cannot enter the chain, if it cannot: bytes that never
    /// arrived, or dimensions other than the worker's profile.
    fn fault(&self, scratch: &Self::Scratch) -> Option<FrameFault>;

    /// Runs the frame (acquired at `t_s`, free of [`RadarFrame::fault`]s)
    /// through `pipeline`.
    fn process<'a>(
        &self,
        scratch: &mut Self::Scratch,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a>;
}

/// Why a radar frame gives no estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FrameFault {
    /// This many bytes of the frame never arrived.
    Incomplete {
        /// At least 1.
        missing_bytes: u32,
    },
    /// The frame's dimensions are not the worker's radar configuration's.
    LayoutMismatch {
        /// The frame's samples per chirp, receivers, transmitters and
        /// loops, as its header gives them.
        frame: [u16; 4],
        /// The same of the worker's radar configuration.
        own: [u16; 4],
    },
}

impl core::fmt::Display for FrameFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Incomplete { missing_bytes } => write!(f, "{missing_bytes} bytes missing"),
            Self::LayoutMismatch { frame, own } => write!(
                f,
                "samples per chirp, RX, TX, loops {frame:?} against the radar configuration's \
                 {own:?}"
            ),
        }
    }
}

impl FrameFault {
    /// The event's code for it.
    pub(crate) fn code(self) -> RadarFault {
        match self {
            Self::Incomplete { .. } => RadarFault::Incomplete,
            Self::LayoutMismatch { .. } => RadarFault::LayoutMismatch,
        }
    }

    /// Bytes that never arrived (0 for a whole frame of another layout).
    pub(crate) fn missing_bytes(self) -> u32 {
        match self {
            Self::Incomplete { missing_bytes } => missing_bytes,
            Self::LayoutMismatch { .. } => 0,
        }
    }
}

impl RadarFrame for RadarCubeFrame {
    /// The layout of the worker's radar configuration.
    type Scratch = RawFrameLayout;

    fn scratch(radar: &RadarConfig) -> Result<RawFrameLayout, RawLayoutError> {
        radar.raw_frame_layout()
    }

    fn fault(&self, own: &RawFrameLayout) -> Option<FrameFault> {
        if !self.is_complete() {
            return Some(FrameFault::Incomplete {
                missing_bytes: self.missing_bytes.max(1),
            });
        }
        // A frame of another profile (other dimensions, even with as many
        // samples) would be misread by the chain.
        let matches = self.layout() == Some(*own)
            && RawCubeView::new(*own, as_complex(self.samples())).is_ok();
        (!matches).then_some(FrameFault::LayoutMismatch {
            frame: [
                self.samples_per_chirp,
                self.rx_channels,
                self.tx_channels,
                self.loops,
            ],
            own: [
                own.samples_per_chirp(),
                own.rx_channels(),
                own.tx_channels(),
                own.loops(),
            ]
            .map(|n| u16::try_from(n).unwrap_or(u16::MAX)),
        })
    }

    fn process<'a>(
        &self,
        own: &mut RawFrameLayout,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a> {
        // The chain reads the samples where they lie, in shared memory;
        // `fault` has checked that they have the worker's layout.
        let cube = RawCubeView::new(*own, as_complex(self.samples()))
            .expect("a frame without fault has the worker's layout");
        pipeline.process_cube(cube, t_s)
    }
}

impl RadarFrame for PointCloudFrame {
    type Scratch = UartFrame;

    fn scratch(_radar: &RadarConfig) -> Result<UartFrame, RawLayoutError> {
        Ok(UartFrame::with_capacity(MAX_POINTS, 0, 0))
    }

    fn fault(&self, _frame: &UartFrame) -> Option<FrameFault> {
        None
    }

    fn process<'a>(
        &self,
        frame: &mut UartFrame,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a> {
        frame.clear();
        frame.header.platform = self.platform;
        frame.points_dropped = self.points_dropped;
        frame
            .points
            .extend(self.points().iter().map(|point| DetectedPoint {
                x_m: point.x_m,
                y_m: point.y_m,
                z_m: point.z_m,
                velocity_mps: Some(point.velocity_mps).filter(|v| !v.is_nan()),
                snr_db: Some(point.snr_db).filter(|v| !v.is_nan()),
                ..DetectedPoint::default()
            }));
        pipeline.process_points(frame, t_s)
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use dimrad_dimensioning::pipeline::Mount;
    use dimrad_pipeline::PipelineConfig;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    const PROFILE: &str = include_str!("../../../config/iwr1642_dimrad.cfg");

    /// A complete cube frame with the dimensions of `radar` but `loops`
    /// loops: one stationary point 2 m away on the boresight (the same tone
    /// on every chirp and receiver) in uniform noise of ±50 counts.
    fn point_frame(radar: &RadarConfig, loops: u16) -> Box<RadarCubeFrame> {
        let layout = radar.raw_frame_layout().unwrap();
        // SAFETY: every bit pattern of a payload is a valid value (`Payload`).
        let mut frame: Box<RadarCubeFrame> = Box::new(unsafe { core::mem::zeroed() });
        frame.samples_per_chirp = layout.samples_per_chirp() as u16;
        frame.rx_channels = layout.rx_channels() as u16;
        frame.tx_channels = layout.tx_channels() as u16;
        frame.loops = loops;
        frame.complete = 1;
        let derived = radar.derived();
        let beat_hz = 2.0 * derived.slope_hz_per_s * 2.0 / 3.0e8;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut noise = move || rng.random_range(-50.0..50.0);
        let count = frame.sample_count();
        for (i, sample) in frame.samples[..count].iter_mut().enumerate() {
            let n = i % layout.samples_per_chirp();
            let phase = 2.0 * PI * beat_hz * n as f64 / derived.sample_rate_hz;
            sample.re = (2000.0 * phase.cos() + noise()).round() as i16;
            sample.im = (2000.0 * phase.sin() + noise()).round() as i16;
        }
        frame
    }

    #[test]
    fn a_cube_of_the_profile_is_read_in_place_and_one_of_another_is_a_layout_fault() {
        let radar = RadarConfig::parse(PROFILE, "iwr1642_dimrad.cfg").unwrap();
        let mount = Mount {
            height_cm: 30.0,
            tilt_rad: -0.35,
        };
        let mut pipeline =
            FramePipeline::new(&radar, &PipelineConfig::default(), mount, None).unwrap();
        let mut own_layout = RadarCubeFrame::scratch(&radar).unwrap();
        let loops = own_layout.loops() as u16;

        let own = point_frame(&radar, loops);
        assert_eq!(own.fault(&own_layout), None);
        let targets = own.process(&mut own_layout, &mut pipeline, 0.0).targets;
        assert!(
            targets.iter().any(|t| (t.range_m - 2.0).abs() < 0.05),
            "{targets:?}"
        );
        // Half the loops: the samples would be misread.
        let other = point_frame(&radar, loops / 2);
        let fault = other.fault(&own_layout).unwrap();
        assert_eq!(fault.code(), RadarFault::LayoutMismatch);
        assert_eq!(fault.missing_bytes(), 0);
        // As many samples in other dimensions (twice the samples per chirp,
        // half the loops): a layout fault too, not a misread frame.
        let mut reshaped = point_frame(&radar, loops);
        reshaped.samples_per_chirp *= 2;
        reshaped.loops /= 2;
        assert_eq!(reshaped.sample_count(), own.sample_count());
        let fault = reshaped.fault(&own_layout).unwrap();
        assert_eq!(fault.code(), RadarFault::LayoutMismatch);
        assert!(fault.to_string().contains("against"), "{fault}");
        // An incomplete frame names its missing bytes, at least one.
        let mut partial = point_frame(&radar, loops);
        partial.complete = 0;
        partial.missing_bytes = 0;
        let fault = partial.fault(&own_layout).unwrap();
        assert_eq!(fault.code(), RadarFault::Incomplete);
        assert_eq!(fault.missing_bytes(), 1);
    }
}
