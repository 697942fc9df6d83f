//! The simulated IWR1642's point clouds from the simulator: each frame is
//! a raw cube of the live simulation ([`dimrad_sim::live`]), run through
//! DimRad's own DSP chain ([`dimrad_dsp::DspChain`]) and encoded as the
//! demo's TLV frame (SDK 2.x Q-format or 3.x float points), so that the
//! `uart` source runs end to end on simulated stairs without hardware.
//!
//! ```
//! use dimrad_core::tlv::{SdkVersion, TlvStreamDecoder, DecoderLimits};
//! use dimrad_devices::iwr1642_sim::SimulatedPointClouds;
//! use dimrad_dsp::DspConfig;
//! use dimrad_sim::live::LiveSimSettings;
//! use dimrad_sim::params::SimParams;
//! use dimrad_sim::simulation::DEFAULT_CFG;
//!
//! let settings = LiveSimSettings { frames: 2, ..LiveSimSettings::default() };
//! let mut device = SimulatedPointClouds::new(
//!     DEFAULT_CFG, "cfg", &settings.apply(SimParams::default()), &settings,
//!     &DspConfig::default(), SdkVersion::from_word(0x0306_0000),
//! )?;
//! let bytes = device.frame(1);
//! let mut decoder = TlvStreamDecoder::new(DecoderLimits::default());
//! let mut points = 0;
//! decoder.push(&bytes, |frame| points = frame.points.len());
//! assert!(points > 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use dimrad_core::dca1000::RawCube;
use dimrad_core::geometry::{polar_to_chip_point, BoardOrientation};
use dimrad_core::tlv::{encode_frame, DetectedPoint, EncodeFrame, PointLayout, SdkVersion};
use dimrad_dsp::{DspBuildError, DspChain, DspConfig};
use dimrad_sim::live::{LiveSimSettings, LiveSimulation};
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::SimulationError;
use thiserror::Error;

use crate::iwr1642::FrameBytes;

/// Why [`SimulatedPointClouds::new`] failed.
#[derive(Debug, Error)]
pub enum SimulatedPointCloudsError {
    /// The simulation cannot be set up.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// The DSP chain cannot be built for the profile.
    #[error(transparent)]
    Dsp(#[from] DspBuildError),
}

/// The demo firmware's frames, computed from the live simulation.
#[derive(Debug)]
pub struct SimulatedPointClouds {
    live: LiveSimulation,
    cube: RawCube,
    chain: DspChain,
    version: SdkVersion,
    q_format: u16,
    points: Vec<DetectedPoint>,
}

impl SimulatedPointClouds {
    /// The device for the radar of `cfg_text` (`source` names it in
    /// errors), the simulator parameters `params` (already
    /// [`LiveSimSettings::apply`]'d), the seed and looping of `settings`,
    /// the DSP chain of `dsp`, and the firmware's SDK `version` (which picks
    /// the point layout).
    pub fn new(
        cfg_text: &str,
        source: &str,
        params: &SimParams,
        settings: &LiveSimSettings,
        dsp: &DspConfig,
        version: SdkVersion,
    ) -> Result<Self, SimulatedPointCloudsError> {
        let live = LiveSimulation::new(cfg_text, source, params, settings)?;
        let radar = live.simulation().config();
        let chain = DspChain::new(radar, dsp)?;
        // SDK 2.x: the finest Q-format whose i16 still holds the profile's
        // maximum range (Q12, 0.24 mm steps, for the shipped 6 m profile).
        let max_range_m = radar.derived().max_range_m.max(1e-3);
        let q_format = (f64::from(i16::MAX) / max_range_m)
            .log2()
            .floor()
            .clamp(0.0, 15.0) as u16;
        let cube = live.simulation().new_cube();
        Ok(Self {
            live,
            cube,
            chain,
            version,
            q_format,
            points: Vec::new(),
        })
    }

    /// The data-port bytes of device frame `frame_number`: the next frame
    /// of the simulation through the DSP chain, as one TLV frame (an empty
    /// frame once a non-looping simulation has ended).
    pub fn frame(&mut self, frame_number: u32) -> Vec<u8> {
        self.points.clear();
        if self
            .live
            .next_frame_into(self.cube.as_mut_slice())
            .is_some()
        {
            let float = self.version.point_layout() == PointLayout::Float;
            for target in self.chain.process(self.cube.view(), None).iter() {
                let [x_m, y_m, z_m] = polar_to_chip_point(
                    target.range_m,
                    target.angle_rad,
                    BoardOrientation::ChipXUp,
                );
                self.points.push(DetectedPoint {
                    x_m,
                    y_m,
                    z_m,
                    // The chain keeps stationary targets only.
                    velocity_mps: float.then_some(0.0),
                    snr_db: float.then_some(target.snr_db),
                    ..DetectedPoint::default()
                });
            }
        }
        let frame = EncodeFrame {
            frame_number,
            points: &self.points,
            q_format: self.q_format,
            side_info: self.version.point_layout() == PointLayout::Float,
            ..EncodeFrame::new(self.version)
        };
        let mut bytes = Vec::new();
        // Coordinates within the profile's range always fit the Q-format,
        // and a frame of at most the chain's target capacity fits a frame.
        encode_frame(&frame, &mut bytes).expect("a simulated frame is encodable");
        bytes
    }

    /// The device's frames for [`crate::iwr1642::Iwr1642Options::frames`].
    pub fn into_frame_bytes(mut self) -> FrameBytes {
        Box::new(move |frame_number| self.frame(frame_number))
    }
}
