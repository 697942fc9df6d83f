//! The two kinds of radar frame the worker reads, turned into the chain's
//! inputs: a raw cube is read in place in shared memory, a point cloud is
//! converted into a buffer reserved at start-up.

use dimrad_core::dca1000::{RawCube, RawCubeView};
use dimrad_core::radar_config::{RadarConfig, RawLayoutError};
use dimrad_core::tlv::{DetectedPoint, UartFrame};
use dimrad_ipc::payload::{as_complex, Payload, PointCloudFrame, RadarCubeFrame, MAX_POINTS};
use dimrad_pipeline::{FramePipeline, FrameResult};

/// A radar payload the worker can run through the chain.
pub(crate) trait RadarFrame: Payload {
    /// Memory reserved at start-up for the chain's input: the converted
    /// point cloud, or the silence that replaces a cube of another profile.
    type Scratch;

    /// The scratch for frames of the radar configuration `radar`.
    fn scratch(radar: &RadarConfig) -> Result<Self::Scratch, RawLayoutError>;

    /// Bytes of the frame that never arrived.
    fn missing_bytes(&self) -> u32;

    /// Runs the frame (acquired at `t_s`) through `pipeline`.
    fn process<'a>(
        &self,
        scratch: &mut Self::Scratch,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a>;
}

impl RadarFrame for RadarCubeFrame {
    /// A zeroed cube of the worker's layout: the silence the chain sees in
    /// place of a frame of another profile.
    type Scratch = RawCube;

    fn scratch(radar: &RadarConfig) -> Result<RawCube, RawLayoutError> {
        Ok(RawCube::new(radar.raw_frame_layout()?))
    }

    fn missing_bytes(&self) -> u32 {
        if self.is_complete() {
            0
        } else {
            self.missing_bytes.max(1)
        }
    }

    fn process<'a>(
        &self,
        silence: &mut RawCube,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a> {
        // The chain reads the samples where they lie, in shared memory. A
        // frame of another profile than the worker's would be misread, so
        // the chain sees silence instead.
        let cube = RawCubeView::new(silence.layout(), as_complex(self.samples()))
            .unwrap_or_else(|_| silence.view());
        pipeline.process_cube(cube, t_s)
    }
}

impl RadarFrame for PointCloudFrame {
    type Scratch = UartFrame;

    fn scratch(_radar: &RadarConfig) -> Result<UartFrame, RawLayoutError> {
        Ok(UartFrame::with_capacity(MAX_POINTS, 0, 0))
    }

    fn missing_bytes(&self) -> u32 {
        0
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
