//! The two kinds of radar frame the worker reads, turned into the chain's
//! inputs in buffers reserved at start-up.

use dimrad_core::dca1000::RawCube;
use dimrad_core::radar_config::{RadarConfig, RawLayoutError};
use dimrad_core::tlv::{DetectedPoint, UartFrame};
use dimrad_ipc::payload::{as_complex, Payload, PointCloudFrame, RadarCubeFrame, MAX_POINTS};
use dimrad_pipeline::{FramePipeline, FrameResult};

/// A radar payload the worker can run through the chain.
pub(crate) trait RadarFrame: Payload {
    /// Scratch memory for one frame's chain input.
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
        cube: &mut RawCube,
        pipeline: &'a mut FramePipeline,
        t_s: f64,
    ) -> FrameResult<'a> {
        let target = cube.as_mut_slice();
        let samples = as_complex(self.samples());
        if samples.len() == target.len() {
            target.copy_from_slice(samples);
        } else {
            // A frame of another profile than the worker's: its samples
            // would be misread, so the chain sees silence instead.
            target.fill(Default::default());
        }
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
