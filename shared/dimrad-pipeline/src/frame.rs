//! [`FramePipeline`]: one radar frame and the IMU samples before it in, the
//! frame's targets and stair estimate out.

use dimrad_core::dca1000::RawCubeView;
use dimrad_core::geometry::{BoardOrientation, RadarTarget};
use dimrad_core::imu::ImuSample;
use dimrad_core::radar_config::RadarConfig;
use dimrad_core::tlv::UartFrame;
use dimrad_dimensioning::inclination::{
    AnklePivot, InclinationEstimate, InclinationFilter, InclinationHistory, InclinationLookupError,
};
use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_dimensioning::pipeline::{Dimensioner, FrameEstimate, Mount};
use dimrad_dimensioning::tracking::StaircaseTracker;
use dimrad_dsp::{DspBuildError, DspChain};

use crate::config::PipelineConfig;

/// Why the chain could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PipelineBuildError {
    /// The DSP chain rejected the radar or DSP configuration.
    #[error("DSP chain: {0}")]
    Dsp(#[from] DspBuildError),
}

/// What the chain made of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameResult<'a> {
    /// Acquisition time on the recording's clock, s.
    pub t_s: f64,
    /// The frame's targets, strongest first, in the chip frame.
    pub targets: &'a [RadarTarget],
    /// Targets that did not fit in the list.
    pub targets_dropped: usize,
    /// γ, rate and gait phase at the frame's time, or why there is none.
    pub inclination: Result<InclinationEstimate, InclinationLookupError>,
    /// The stair estimate (`None` when the IMU could not give γ).
    pub estimate: Option<FrameEstimate>,
}

/// The per-frame chain: DSP (for raw cubes), IMU inclination, dimensioning,
/// network and the tracker. Everything is sized at construction; processing a
/// frame or an IMU sample allocates nothing.
#[derive(Debug)]
pub struct FramePipeline {
    dsp: DspChain,
    dimensioner: Dimensioner,
    filter: InclinationFilter,
    history: InclinationHistory,
    point_targets: Vec<RadarTarget>,
    point_targets_dropped: usize,
    orientation: BoardOrientation,
}

impl FramePipeline {
    /// A chain for one radar configuration and mount, with an optional
    /// enhancement network.
    pub fn new(
        radar: &RadarConfig,
        config: &PipelineConfig,
        mount: Mount,
        network: Option<EnhancementNetwork>,
    ) -> Result<Self, PipelineBuildError> {
        Ok(Self {
            dsp: DspChain::new(radar, &config.dsp)?,
            dimensioner: Dimensioner::new(config.dimensioning, mount, network),
            filter: InclinationFilter::new(config.imu_filter).with_ankle_pivot(AnklePivot {
                sensor_height_m: mount.height_cm / 100.0,
                tilt_rad: mount.tilt_rad,
            }),
            history: InclinationHistory::new(
                config.imu_history.capacity,
                config.imu_history.stale_after_s,
            ),
            point_targets: Vec::with_capacity(config.dsp.max_targets),
            point_targets_dropped: 0,
            orientation: BoardOrientation::ChipXUp,
        })
    }

    /// For UART point clouds from a board mounted the other way up.
    pub fn with_orientation(mut self, orientation: BoardOrientation) -> Self {
        self.orientation = orientation;
        self
    }

    /// Whether an enhancement network is loaded.
    pub fn has_network(&self) -> bool {
        self.dimensioner.has_network()
    }

    /// The parts of the chain that carry state from frame to frame
    /// (`crate::state`).
    pub(crate) fn saved_parts(
        &self,
    ) -> (&InclinationFilter, &InclinationHistory, &StaircaseTracker) {
        (&self.filter, &self.history, self.dimensioner.tracker())
    }

    /// Puts restored parts in place (`crate::state`, after its checks).
    pub(crate) fn restore_parts(
        &mut self,
        filter: InclinationFilter,
        history: Vec<InclinationEstimate>,
        tracker: StaircaseTracker,
    ) {
        self.filter = filter;
        self.history.continue_from(history);
        *self.dimensioner.tracker_mut() = tracker;
    }

    /// Takes one IMU sample (in time order); returns the filter's estimate.
    pub fn push_imu(&mut self, sample: &ImuSample) -> InclinationEstimate {
        let estimate = self.filter.update(sample);
        self.history.push(estimate);
        estimate
    }

    /// Starts a new approach: forgets the fused estimate and the IMU history.
    pub fn start_approach(&mut self) {
        self.dimensioner.start_approach();
        self.history.clear();
    }

    /// Runs a raw ADC cube acquired at `t_s` through the DSP chain and the
    /// dimensioning. The samples are read where they lie (a view of a frame
    /// in shared memory needs no copy).
    ///
    /// # Panics
    /// If `cube` has another layout than the radar configuration's.
    pub fn process_cube(&mut self, cube: RawCubeView<'_>, t_s: f64) -> FrameResult<'_> {
        let targets = self.dsp.process(cube, None);
        let dropped = targets.dropped();
        let (inclination, estimate) = Self::dimension(
            &self.history,
            &mut self.dimensioner,
            targets.as_slice(),
            t_s,
        );
        FrameResult {
            t_s,
            targets: self.dsp.targets().as_slice(),
            targets_dropped: dropped,
            inclination,
            estimate,
        }
    }

    /// Runs the chip's point cloud of a UART frame acquired at `t_s` through
    /// the dimensioning (the chip has done the DSP).
    pub fn process_points(&mut self, frame: &UartFrame, t_s: f64) -> FrameResult<'_> {
        self.point_targets_dropped =
            point_targets(frame, self.orientation, &mut self.point_targets);
        let (inclination, estimate) = Self::dimension(
            &self.history,
            &mut self.dimensioner,
            &self.point_targets,
            t_s,
        );
        FrameResult {
            t_s,
            targets: &self.point_targets,
            targets_dropped: self.point_targets_dropped,
            inclination,
            estimate,
        }
    }

    fn dimension(
        history: &InclinationHistory,
        dimensioner: &mut Dimensioner,
        targets: &[RadarTarget],
        t_s: f64,
    ) -> (
        Result<InclinationEstimate, InclinationLookupError>,
        Option<FrameEstimate>,
    ) {
        let inclination = history.at(t_s);
        let estimate = inclination.as_ref().ok().map(|inclination| {
            dimensioner.process(targets, inclination.gamma_rad, inclination.odometry)
        });
        (inclination, estimate)
    }
}

/// Converts the chip's points to targets, strongest first, into `targets`
/// (cleared first, never grown past its capacity); returns how many did not
/// fit. Strength: the side-info SNR (SDK 3.x), else the peak value in dB
/// (SDK 2.x).
pub fn point_targets(
    frame: &UartFrame,
    orientation: BoardOrientation,
    targets: &mut Vec<RadarTarget>,
) -> usize {
    targets.clear();
    let mut dropped = 0;
    for point in &frame.points {
        let polar = point.polar(orientation);
        let peak_db = point
            .peak_val
            .map(|peak| 20.0 * f32::from(peak.max(1)).log10());
        let power_db = point.snr_db.or(peak_db).unwrap_or(0.0);
        let target = RadarTarget {
            range_m: polar.range_m,
            angle_rad: polar.angle_rad,
            power_db,
            snr_db: point.snr_db.unwrap_or(power_db),
        };
        let at = targets.partition_point(|kept| kept.power_db >= target.power_db);
        if targets.len() == targets.capacity() {
            dropped += 1;
            if at == targets.len() {
                continue;
            }
            targets.pop();
        }
        targets.insert(at, target);
    }
    dropped
}
