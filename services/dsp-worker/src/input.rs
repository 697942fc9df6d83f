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
        // frame of another profile than the worker's (other dimensions, even
        // with as many samples) would be misread, so the chain sees silence.
        let cube = match self.layout() {
            Some(layout) if layout == silence.layout() => {
                RawCubeView::new(layout, as_complex(self.samples()))
                    .unwrap_or_else(|_| silence.view())
            }
            _ => silence.view(),
        };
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
    fn a_cube_of_the_profile_is_read_in_place_and_one_of_another_is_silence() {
        let radar = RadarConfig::parse(PROFILE, "iwr1642_dimrad.cfg").unwrap();
        let mount = Mount {
            height_cm: 30.0,
            tilt_rad: -0.35,
        };
        let mut pipeline =
            FramePipeline::new(&radar, &PipelineConfig::default(), mount, None).unwrap();
        let mut silence = RadarCubeFrame::scratch(&radar).unwrap();
        let loops = radar.raw_frame_layout().unwrap().loops() as u16;

        let own = point_frame(&radar, loops);
        let targets = own.process(&mut silence, &mut pipeline, 0.0).targets;
        assert!(
            targets.iter().any(|t| (t.range_m - 2.0).abs() < 0.05),
            "{targets:?}"
        );
        // Half the loops: the samples would be misread, the chain sees silence.
        let other = point_frame(&radar, loops / 2);
        let targets = other.process(&mut silence, &mut pipeline, 0.1).targets;
        assert!(targets.is_empty(), "{targets:?}");
        // As many samples in other dimensions (twice the samples per chirp,
        // half the loops): silence too, not a misread frame.
        let mut reshaped = point_frame(&radar, loops);
        reshaped.samples_per_chirp *= 2;
        reshaped.loops /= 2;
        assert_eq!(reshaped.sample_count(), own.sample_count());
        let targets = reshaped.process(&mut silence, &mut pipeline, 0.2).targets;
        assert!(targets.is_empty(), "{targets:?}");
        assert!(silence.as_slice().iter().all(|x| x.re == 0 && x.im == 0));
    }
}
