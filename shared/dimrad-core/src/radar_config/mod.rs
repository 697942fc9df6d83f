//! A TI mmWave CLI `.cfg` file (xWR16xx, SDK 2.x/3.x demo) parsed into a
//! typed, validated radar configuration, and the radar parameters derived
//! from it.
//!
//! Every radar parameter DimRad uses comes from this file (conventions §3.1);
//! nothing is hard-coded to one profile. The parser keeps every command line
//! in file order so the radar reader can send the file to the device as it
//! is, and reports commands it does not interpret as [`CfgWarning`]s.
//!
//! ```
//! use dimrad_core::radar_config::RadarConfig;
//!
//! let text = "\
//! % two TX, four RX, 8 loops of 2 chirps every 100 ms
//! channelCfg 15 3 0
//! adcCfg 2 1
//! profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 30
//! chirpCfg 0 0 0 0 0 0 0 1
//! chirpCfg 1 1 0 0 0 0 0 2
//! frameCfg 0 1 8 0 100 1 0
//! ";
//! let cfg = RadarConfig::parse(text, "example.cfg")?;
//! let derived = cfg.derived();
//! assert!((derived.range_resolution_m - 0.0417).abs() < 1e-4);
//! assert_eq!(derived.virtual_antennas, 8);
//! assert_eq!(cfg.tx_order(), &[0, 1]);
//! # Ok::<(), dimrad_core::radar_config::CfgError>(())
//! ```

mod args;
mod derived;
mod error;
mod limits;

use num_complex::Complex;

use crate::dca1000::{LayoutError, RawFrameLayout};

use args::{Args, CommandSpec, Location};
pub use derived::{DerivedParams, PHYSICAL_SPEED_OF_LIGHT_M_PER_S, SDK_SPEED_OF_LIGHT_M_PER_S};
pub use error::{CfgError, CfgErrorKind, CfgWarning, NumberKind};

/// Virtual channels of the xWR16xx (2 TX × 4 RX), as compRangeBiasAndRxChanPhase
/// lists them.
pub const VIRTUAL_CHANNELS: usize = 8;

/// Lowest frequency the chip may sweep, GHz.
pub const BAND_START_GHZ: f64 = 76.0;
/// Highest frequency the chip may sweep, GHz.
pub const BAND_END_GHZ: f64 = 81.0;

/// Slack for comparing times and frequencies computed from decimal text
/// (e.g. a 48 µs sampling window that exactly fills its ramp).
const TOLERANCE: f64 = 1e-9;

/// One `profileCfg`: the shape of a chirp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileCfg {
    /// Profile id that chirpCfg lines refer to.
    pub profile_id: u32,
    /// Frequency at the start of the ramp, GHz.
    pub start_frequency_ghz: f64,
    /// Time between the end of one ramp and the start of the next, µs.
    pub idle_time_us: f64,
    /// Time from the start of the ramp to the first ADC sample, µs.
    pub adc_start_time_us: f64,
    /// Duration of the ramp, µs.
    pub ramp_end_time_us: f64,
    /// TX output power back-off code (0 = full power).
    pub tx_out_power_backoff_code: u32,
    /// TX phase shifter code.
    pub tx_phase_shifter: u32,
    /// Frequency slope S, MHz/µs.
    pub freq_slope_mhz_per_us: f64,
    /// TX start time relative to the ramp, µs.
    pub tx_start_time_us: f64,
    /// ADC samples per chirp N_s.
    pub num_adc_samples: u32,
    /// ADC output sample rate f_s, ksps.
    pub dig_out_sample_rate_ksps: u32,
    /// First high-pass filter corner code (0 = 175 kHz, ...).
    pub hpf_corner_freq1_code: u32,
    /// Second high-pass filter corner code (0 = 350 kHz, ...).
    pub hpf_corner_freq2_code: u32,
    /// RX gain, dB.
    pub rx_gain_db: u32,
}

/// One `chirpCfg`: chirp indices `start_idx..=end_idx` and their transmitter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChirpCfg {
    /// First chirp index this line defines.
    pub start_idx: u32,
    /// Last chirp index this line defines (inclusive).
    pub end_idx: u32,
    /// Profile the chirps use.
    pub profile_id: u32,
    /// Start frequency offset from the profile, MHz.
    pub start_freq_var_mhz: f64,
    /// Slope offset from the profile, kHz/µs.
    pub freq_slope_var_khz_per_us: f64,
    /// Idle time offset from the profile, µs.
    pub idle_time_var_us: f64,
    /// ADC start time offset from the profile, µs.
    pub adc_start_time_var_us: f64,
    /// Transmitters of the chirp, bit 0 = TX1; exactly one bit is set.
    pub tx_enable_mask: u32,
}

/// The `frameCfg`: which chirps make a frame, how often, how many frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameCfg {
    /// First chirp index of a loop.
    pub chirp_start_idx: u32,
    /// Last chirp index of a loop (inclusive).
    pub chirp_end_idx: u32,
    /// Loops per frame (N_P in the paper).
    pub num_loops: u32,
    /// Frames to send, 0 = until sensorStop.
    pub num_frames: u32,
    /// Frame period, ms.
    pub frame_periodicity_ms: f64,
    /// 1 = software trigger, 2 = hardware trigger.
    pub trigger_select: u32,
    /// Delay of the frame after its trigger, ms.
    pub frame_trigger_delay_ms: f64,
}

/// The `channelCfg`: enabled receivers and transmitters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelCfg {
    /// Receivers, bit 0 = RX1; at least one bit is set.
    pub rx_enable_mask: u32,
    /// Transmitters, bit 0 = TX1; at least one bit is set.
    pub tx_enable_mask: u32,
    /// Cascading mode; always 0 (single chip).
    pub cascading: u32,
}

impl ChannelCfg {
    /// Number of enabled receivers.
    pub fn rx_count(&self) -> u32 {
        self.rx_enable_mask.count_ones()
    }
}

/// ADC resolution chosen by `adcCfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdcBits {
    /// Code 0.
    Bits12,
    /// Code 1.
    Bits14,
    /// Code 2; the sample words are 16 bit in every case.
    Bits16,
}

/// ADC output format chosen by `adcCfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdcOutputFmt {
    /// Code 0: real samples, half the complex range.
    Real,
    /// Code 1: complex, image band filtered.
    Complex1x,
    /// Code 2: complex, image band kept.
    Complex2x,
}

impl AdcOutputFmt {
    /// Whether samples are I/Q pairs.
    pub fn is_complex(self) -> bool {
        !matches!(self, Self::Real)
    }

    /// Bytes per sample and receiver: two 16-bit words for complex, one for real.
    pub fn bytes_per_sample(self) -> u32 {
        if self.is_complex() {
            4
        } else {
            2
        }
    }
}

/// The `adcCfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AdcCfg {
    /// ADC resolution.
    pub bits: AdcBits,
    /// Real or complex sampling.
    pub output_fmt: AdcOutputFmt,
}

/// The `adcbufCfg`: how samples are laid out in the ADC buffer (and on LVDS).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AdcBufCfg {
    /// Sub-frame the line applies to, -1 = all.
    pub sub_frame_idx: i32,
    /// Output format code 0 = complex (written as `true`), 1 = real.
    pub output_complex: bool,
    /// Code 1 (`true`): Q in the low half of each word pair, I in the high.
    pub sample_swap: bool,
    /// Code 0 (`true`): RX channels interleaved; code 1: one RX after another.
    pub interleaved: bool,
    /// Chirps buffered before the ADC buffer signals the DSP.
    pub chirp_threshold: u32,
}

/// The `compRangeBiasAndRxChanPhase`: a range offset and one complex gain per
/// virtual channel that the device (and the host DSP) apply to the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeBiasRxPhaseComp {
    /// Subtracted from every range, m.
    pub range_bias_m: f64,
    /// Multiplies virtual channel k = 4·tx + rx.
    pub rx_channel_phase: [Complex<f64>; VIRTUAL_CHANNELS],
}

impl Default for RangeBiasRxPhaseComp {
    /// No bias, unit gains: what the device uses when the line is absent.
    fn default() -> Self {
        Self {
            range_bias_m: 0.0,
            rx_channel_phase: [Complex::new(1.0, 0.0); VIRTUAL_CHANNELS],
        }
    }
}

/// One command line of the file, as it is to be sent to the device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CfgLine {
    /// 1-based line number in the file.
    pub line: usize,
    /// The line without leading and trailing whitespace (`\r` included).
    pub text: String,
}

/// A parsed and validated radar configuration.
///
/// Only [`RadarConfig::parse`] builds one, so the invariants it checks (every
/// frame chirp defined, one profile and one TX per chirp, a sampling window
/// inside the ramp, ...) hold for every value and the derived parameters
/// need no error path.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarConfig {
    profiles: Vec<ProfileCfg>,
    chirps: Vec<ChirpCfg>,
    frame: FrameCfg,
    channels: ChannelCfg,
    adc: AdcCfg,
    adcbuf: Option<AdcBufCfg>,
    compensation: RangeBiasRxPhaseComp,
    commands: Vec<CfgLine>,
    warnings: Vec<CfgWarning>,
    /// Index into `profiles` of the profile all frame chirps use.
    frame_profile: usize,
    /// Physical TX (0 = TX1) of each chirp of one loop, in frame order.
    tx_order: Vec<usize>,
}

impl RadarConfig {
    /// Parses and validates a `.cfg` text; `source` is the file name used in
    /// error messages. Never prints: uninterpreted commands become
    /// [`RadarConfig::warnings`].
    pub fn parse(text: &str, source: &str) -> Result<RadarConfig, CfgError> {
        let mut collected = Collected::default();
        for (index, raw) in text.lines().enumerate() {
            collected.line(raw.trim(), source, index + 1)?;
        }
        collected.finish(source)
    }

    /// All profiles in file order; the frame uses [`RadarConfig::profile`].
    pub fn profiles(&self) -> &[ProfileCfg] {
        &self.profiles
    }

    /// The profile every chirp of the frame uses.
    pub fn profile(&self) -> &ProfileCfg {
        &self.profiles[self.frame_profile]
    }

    /// All chirpCfg lines in file order.
    pub fn chirps(&self) -> &[ChirpCfg] {
        &self.chirps
    }

    /// The frameCfg.
    pub fn frame(&self) -> &FrameCfg {
        &self.frame
    }

    /// The channelCfg.
    pub fn channels(&self) -> &ChannelCfg {
        &self.channels
    }

    /// The adcCfg.
    pub fn adc(&self) -> &AdcCfg {
        &self.adc
    }

    /// The adcbufCfg, if the file has one.
    pub fn adcbuf(&self) -> Option<&AdcBufCfg> {
        self.adcbuf.as_ref()
    }

    /// The range-bias and RX-phase compensation; identity when the file has none.
    pub fn compensation(&self) -> &RangeBiasRxPhaseComp {
        &self.compensation
    }

    /// Every non-comment, non-blank line in file order, to send to the device.
    pub fn commands(&self) -> &[CfgLine] {
        &self.commands
    }

    /// What the parser noticed but did not reject.
    pub fn warnings(&self) -> &[CfgWarning] {
        &self.warnings
    }

    /// Physical TX index (0 = TX1) of each chirp of one loop, in frame order
    /// (frameCfg chirpStartIdx..=chirpEndIdx); every loop of the frame repeats
    /// it. Maps chirp data to virtual channels k = 4·tx + rx (conventions §2).
    pub fn tx_order(&self) -> &[usize] {
        &self.tx_order
    }

    /// The shape of one raw ADC frame as the DCA1000 records it: samples per
    /// chirp, enabled RX, chirps per loop (TDM), loops. Fails when the
    /// profile is outside what the raw-capture path supports (real-valued
    /// ADC output, an odd sample count, more than 3 chirps per loop, ...).
    pub fn raw_frame_layout(&self) -> Result<RawFrameLayout, RawLayoutError> {
        if !self.adc.output_fmt.is_complex() {
            return Err(RawLayoutError::RealAdcOutput);
        }
        RawFrameLayout::new(
            self.profile().num_adc_samples as usize,
            self.channels.rx_count() as usize,
            self.tx_order.len(),
            self.frame.num_loops as usize,
        )
        .map_err(RawLayoutError::Layout)
    }
}

/// Why a configuration has no raw ADC frame layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RawLayoutError {
    /// adcCfg selects real-valued output; DCA1000 capture is complex only.
    #[error(
        "adcCfg selects real ADC output; raw capture needs complex output (adcOutputFmt 1 or 2)"
    )]
    RealAdcOutput,
    /// The dimensions do not make a valid raw frame.
    #[error("{0}")]
    Layout(LayoutError),
}

const PROFILE: CommandSpec = CommandSpec {
    name: "profileCfg",
    args: &[
        "profileId",
        "startFreq GHz",
        "idleTime us",
        "adcStartTime us",
        "rampEndTime us",
        "txOutPower",
        "txPhaseShifter",
        "freqSlopeConst MHz/us",
        "txStartTime us",
        "numAdcSamples",
        "digOutSampleRate ksps",
        "hpfCornerFreq1",
        "hpfCornerFreq2",
        "rxGain dB",
    ],
    optional: 0,
};

const CHIRP: CommandSpec = CommandSpec {
    name: "chirpCfg",
    args: &[
        "startIdx",
        "endIdx",
        "profileId",
        "startFreqVar MHz",
        "freqSlopeVar kHz/us",
        "idleTimeVar us",
        "adcStartTimeVar us",
        "txEnable",
    ],
    optional: 0,
};

const FRAME: CommandSpec = CommandSpec {
    name: "frameCfg",
    args: &[
        "chirpStartIdx",
        "chirpEndIdx",
        "numLoops",
        "numFrames",
        "framePeriodicity ms",
        "triggerSelect",
        "frameTriggerDelay ms",
    ],
    optional: 0,
};

const CHANNEL: CommandSpec = CommandSpec {
    name: "channelCfg",
    args: &["rxChannelEn", "txChannelEn", "cascading"],
    optional: 0,
};

const ADC: CommandSpec = CommandSpec {
    name: "adcCfg",
    args: &["numADCBits", "adcOutputFmt"],
    optional: 0,
};

const ADCBUF: CommandSpec = CommandSpec {
    name: "adcbufCfg",
    args: &[
        "subFrameIdx",
        "adcOutputFmt",
        "sampleSwap",
        "chanInterleave",
        "chirpThreshold",
    ],
    optional: 0,
};

const COMPENSATION: CommandSpec = CommandSpec {
    name: "compRangeBiasAndRxChanPhase",
    args: &[
        "rangeBias m",
        "re 0",
        "im 0",
        "re 1",
        "im 1",
        "re 2",
        "im 2",
        "re 3",
        "im 3",
        "re 4",
        "im 4",
        "re 5",
        "im 5",
        "re 6",
        "im 6",
        "re 7",
        "im 7",
    ],
    optional: 0,
};

const GUI_MONITOR: CommandSpec = CommandSpec {
    name: "guiMonitor",
    args: &[
        "subFrameIdx",
        "detectedObjects",
        "logMagRange",
        "noiseProfile",
        "rangeAzimuthHeatMap",
        "rangeDopplerHeatMap",
        "statsInfo",
    ],
    optional: 0,
};

/// SDK 2.x has 8 arguments; SDK 3.x adds peakGroupingEn.
const CFAR: CommandSpec = CommandSpec {
    name: "cfarCfg",
    args: &[
        "subFrameIdx",
        "procDirection",
        "averageMode",
        "winLen",
        "guardLen",
        "noiseDiv",
        "cyclicMode",
        "thresholdScale",
        "peakGroupingEn",
    ],
    optional: 1,
};

const DFE_OUTPUT_MODE: CommandSpec = CommandSpec {
    name: "dfeDataOutputMode",
    args: &["modeType"],
    optional: 0,
};

const SENSOR_START: CommandSpec = CommandSpec {
    name: "sensorStart",
    args: &["doReconfig"],
    optional: 1,
};

const SENSOR_STOP: CommandSpec = CommandSpec {
    name: "sensorStop",
    args: &[],
    optional: 0,
};

const FLUSH: CommandSpec = CommandSpec {
    name: "flushCfg",
    args: &[],
    optional: 0,
};

/// Demo commands the host passes to the device without interpreting them.
const PASSED_THROUGH: &[&str] = &[
    "lowPower",
    "peakGrouping",
    "multiObjBeamForming",
    "clutterRemoval",
    "calibDcRangeSig",
    "extendedMaxVelocity",
    "bpmCfg",
    "lvdsStreamCfg",
    "nearFieldCfg",
    "aoaFovCfg",
    "cfarFovCfg",
    "calibData",
    "measureRangeBiasAndRxChanPhase",
    "CQRxSatMonitor",
    "CQSigImgMonitor",
    "analogMonitor",
];

/// The commands seen so far, each with its line.
#[derive(Default)]
struct Collected {
    profiles: Vec<(usize, ProfileCfg)>,
    chirps: Vec<(usize, ChirpCfg)>,
    frame: Option<(usize, FrameCfg)>,
    channels: Option<(usize, ChannelCfg)>,
    adc: Option<(usize, AdcCfg)>,
    adcbuf: Option<(usize, AdcBufCfg)>,
    compensation: Option<(usize, RangeBiasRxPhaseComp)>,
    commands: Vec<CfgLine>,
    warnings: Vec<CfgWarning>,
}

impl Collected {
    /// Takes one trimmed line.
    fn line(&mut self, text: &str, file: &str, line: usize) -> Result<(), CfgError> {
        if text.is_empty() || text.starts_with('%') {
            return Ok(());
        }
        self.commands.push(CfgLine {
            line,
            text: text.to_owned(),
        });
        let mut words = text.split_whitespace();
        let Some(name) = words.next() else {
            return Ok(());
        };
        let args = move |spec: &'static CommandSpec| Args::new(spec, words.collect(), file, line);
        match name {
            "profileCfg" => self.add_profile(parse_profile(&args(&PROFILE)?)?, file, line)?,
            "chirpCfg" => self.add_chirp(parse_chirp(&args(&CHIRP)?)?, file, line)?,
            "frameCfg" => {
                let frame = parse_frame(&args(&FRAME)?)?;
                set_once(&mut self.frame, frame, file, line, FRAME.name)?;
            }
            "channelCfg" => {
                let channels = parse_channels(&args(&CHANNEL)?)?;
                set_once(&mut self.channels, channels, file, line, CHANNEL.name)?;
            }
            "adcCfg" => {
                let adc = parse_adc(&args(&ADC)?)?;
                set_once(&mut self.adc, adc, file, line, ADC.name)?;
            }
            "adcbufCfg" => {
                let adcbuf = parse_adcbuf(&args(&ADCBUF)?)?;
                set_once(&mut self.adcbuf, adcbuf, file, line, ADCBUF.name)?;
            }
            "compRangeBiasAndRxChanPhase" => {
                let comp = parse_compensation(&args(&COMPENSATION)?)?;
                set_once(&mut self.compensation, comp, file, line, COMPENSATION.name)?;
            }
            "dfeDataOutputMode" => {
                args(&DFE_OUTPUT_MODE)?.get_where(0, |mode: u32| mode == 1, "1 (frame mode); the host supports neither continuous (2) nor advanced-frame (3) mode")?;
            }
            "guiMonitor" => args(&GUI_MONITOR)?.check_all_numeric()?,
            "cfarCfg" => args(&CFAR)?.check_all_numeric()?,
            "sensorStart" => args(&SENSOR_START)?.check_all_numeric()?,
            "sensorStop" => drop(args(&SENSOR_STOP)?),
            "flushCfg" => drop(args(&FLUSH)?),
            _ if PASSED_THROUGH.contains(&name) => self.warn(
                line,
                name,
                "not interpreted by the host; sent to the device as it is",
            ),
            _ => self.warn(
                line,
                name,
                "unknown command; sent to the device as it is, which may reject it",
            ),
        }
        Ok(())
    }

    fn add_profile(
        &mut self,
        profile: ProfileCfg,
        file: &str,
        line: usize,
    ) -> Result<(), CfgError> {
        let previous = self
            .profiles
            .iter()
            .find(|(_, p)| p.profile_id == profile.profile_id);
        if let Some(&(first_line, _)) = previous {
            return Err(
                location(file, line, PROFILE.name).error(CfgErrorKind::DuplicateProfile {
                    profile_id: profile.profile_id,
                    first_line,
                }),
            );
        }
        self.profiles.push((line, profile));
        Ok(())
    }

    fn add_chirp(&mut self, chirp: ChirpCfg, file: &str, line: usize) -> Result<(), CfgError> {
        let overlap = self
            .chirps
            .iter()
            .find(|(_, c)| c.start_idx <= chirp.end_idx && chirp.start_idx <= c.end_idx);
        if let Some(&(first_line, ref other)) = overlap {
            return Err(
                location(file, line, CHIRP.name).error(CfgErrorKind::ChirpOverlap {
                    index: chirp.start_idx.max(other.start_idx),
                    first_line,
                }),
            );
        }
        let varies = [
            chirp.start_freq_var_mhz,
            chirp.freq_slope_var_khz_per_us,
            chirp.idle_time_var_us,
            chirp.adc_start_time_var_us,
        ]
        .iter()
        .any(|&v| v != 0.0);
        if varies {
            self.warn(
                line,
                CHIRP.name,
                "non-zero variations: the host processes every chirp with its profile's values",
            );
        }
        self.chirps.push((line, chirp));
        Ok(())
    }

    fn warn(&mut self, line: usize, command: &str, message: &str) {
        self.warnings.push(CfgWarning {
            line,
            command: command.to_owned(),
            message: message.to_owned(),
        });
    }

    /// Cross-checks the commands against each other and builds the config.
    fn finish(mut self, file: &str) -> Result<RadarConfig, CfgError> {
        let missing = |command| {
            Location {
                file,
                line: None,
                command,
            }
            .error(CfgErrorKind::Missing(command))
        };
        if self.profiles.is_empty() {
            return Err(missing(PROFILE.name));
        }
        if self.chirps.is_empty() {
            return Err(missing(CHIRP.name));
        }
        let (frame_line, frame) = self.frame.ok_or_else(|| missing(FRAME.name))?;
        let (_, channels) = self.channels.ok_or_else(|| missing(CHANNEL.name))?;
        let (adc_line, adc) = self.adc.ok_or_else(|| missing(ADC.name))?;

        // Index into `profiles` of each chirp's profile.
        let mut chirp_profiles = Vec::with_capacity(self.chirps.len());
        for &(line, ref chirp) in &self.chirps {
            let at = location(file, line, CHIRP.name);
            let profile = self
                .profiles
                .iter()
                .position(|(_, p)| p.profile_id == chirp.profile_id)
                .ok_or_else(|| {
                    at.error(CfgErrorKind::UnknownProfile {
                        profile_id: chirp.profile_id,
                    })
                })?;
            chirp_profiles.push(profile);
            if chirp.tx_enable_mask & !channels.tx_enable_mask != 0 {
                return Err(at.error(CfgErrorKind::TxNotEnabled {
                    chirp_mask: chirp.tx_enable_mask,
                    channel_mask: channels.tx_enable_mask,
                }));
            }
        }

        // Index into `chirps` of each chirp of one loop of the frame.
        let at_frame = location(file, frame_line, FRAME.name);
        let frame_chirps = (frame.chirp_start_idx..=frame.chirp_end_idx)
            .map(|index| {
                self.chirps
                    .iter()
                    .position(|(_, c)| (c.start_idx..=c.end_idx).contains(&index))
                    .ok_or_else(|| {
                        at_frame.error(CfgErrorKind::ChirpNotDefined {
                            index,
                            start: frame.chirp_start_idx,
                            end: frame.chirp_end_idx,
                        })
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        // parse_frame guarantees start <= end, so the frame has a first chirp.
        let frame_profile = chirp_profiles[frame_chirps[0]];
        if let Some(&other) = frame_chirps
            .iter()
            .find(|&&c| chirp_profiles[c] != frame_profile)
        {
            return Err(at_frame.error(CfgErrorKind::MixedProfiles {
                first: self.profiles[frame_profile].1.profile_id,
                other: self.chirps[other].1.profile_id,
            }));
        }
        let tx_order = frame_chirps
            .iter()
            .map(|&c| self.chirps[c].1.tx_enable_mask.trailing_zeros() as usize)
            .collect();

        let profile = &self.profiles[frame_profile].1;
        let chirp_period_us = profile.idle_time_us + profile.ramp_end_time_us;
        let chirps = (frame.chirp_end_idx - frame.chirp_start_idx + 1) * frame.num_loops;
        let needed_ms = f64::from(chirps) * chirp_period_us / 1000.0;
        if frame.frame_periodicity_ms + TOLERANCE < needed_ms {
            return Err(at_frame.error(CfgErrorKind::FramePeriodTooShort {
                period_ms: frame.frame_periodicity_ms,
                needed_ms,
                chirps,
                chirp_period_us,
            }));
        }

        if let Some((line, adcbuf)) = self.adcbuf {
            if adcbuf.output_complex != adc.output_fmt.is_complex() {
                self.warn(
                    line,
                    ADCBUF.name,
                    &format!(
                        "adcOutputFmt disagrees with adcCfg on line {adc_line} (real vs complex); \
                         the host follows adcCfg"
                    ),
                );
            }
        }

        Ok(RadarConfig {
            profiles: self.profiles.into_iter().map(|(_, p)| p).collect(),
            chirps: self.chirps.into_iter().map(|(_, c)| c).collect(),
            frame,
            channels,
            adc,
            adcbuf: self.adcbuf.map(|(_, b)| b),
            compensation: self.compensation.map(|(_, c)| c).unwrap_or_default(),
            commands: self.commands,
            warnings: self.warnings,
            frame_profile,
            tx_order,
        })
    }
}

fn location<'f>(file: &'f str, line: usize, command: &'static str) -> Location<'f> {
    Location {
        file,
        line: Some(line),
        command,
    }
}

/// Stores a command that may appear once per file.
fn set_once<T>(
    slot: &mut Option<(usize, T)>,
    value: T,
    file: &str,
    line: usize,
    command: &'static str,
) -> Result<(), CfgError> {
    if let Some((first_line, _)) = slot {
        return Err(
            location(file, line, command).error(CfgErrorKind::Duplicate {
                first_line: *first_line,
            }),
        );
    }
    *slot = Some((line, value));
    Ok(())
}

fn parse_profile(a: &Args) -> Result<ProfileCfg, CfgError> {
    let profile = ProfileCfg {
        profile_id: a.get_in(0, &limits::PROFILE_ID)?,
        start_frequency_ghz: a.get(1)?,
        idle_time_us: a.get_in(2, &limits::IDLE_TIME_US)?,
        adc_start_time_us: a.get_in(3, &limits::ADC_START_TIME_US)?,
        ramp_end_time_us: a.get_in(4, &limits::RAMP_END_TIME_US)?,
        tx_out_power_backoff_code: a.get_in(5, &limits::TX_OUT_POWER)?,
        tx_phase_shifter: a.get_in(6, &limits::TX_PHASE_SHIFTER)?,
        freq_slope_mhz_per_us: a.get_in(7, &limits::FREQ_SLOPE_MHZ_PER_US)?,
        tx_start_time_us: a.get_in(8, &limits::TX_START_TIME_US)?,
        num_adc_samples: a.get_in(9, &limits::NUM_ADC_SAMPLES)?,
        dig_out_sample_rate_ksps: a.get_in(10, &limits::DIG_OUT_SAMPLE_RATE_KSPS)?,
        hpf_corner_freq1_code: a.get_in(11, &limits::HPF_CORNER_CODE)?,
        hpf_corner_freq2_code: a.get_in(12, &limits::HPF_CORNER_CODE)?,
        rx_gain_db: a.get_where(
            13,
            |gain: u32| gain <= 0xFF && limits::RX_GAIN_DB.range.contains(&(gain & 0x3F)),
            limits::RX_GAIN_DB.expected,
        )?,
    };
    let sampling_us =
        f64::from(profile.num_adc_samples) * 1000.0 / f64::from(profile.dig_out_sample_rate_ksps);
    let window_end_us = profile.adc_start_time_us + sampling_us;
    if window_end_us > profile.ramp_end_time_us + TOLERANCE {
        return Err(a.at.error(CfgErrorKind::SamplingWindow {
            window_end_us,
            ramp_end_us: profile.ramp_end_time_us,
        }));
    }
    let start_ghz = profile.start_frequency_ghz;
    let end_ghz = start_ghz + profile.freq_slope_mhz_per_us * profile.ramp_end_time_us / 1000.0;
    if start_ghz < BAND_START_GHZ - TOLERANCE || end_ghz > BAND_END_GHZ + TOLERANCE {
        return Err(a
            .at
            .error(CfgErrorKind::SweepOutOfBand { start_ghz, end_ghz }));
    }
    Ok(profile)
}

/// Argument `i` as a chirp index; the chip has 512 chirp slots.
fn chirp_index(a: &Args, i: usize) -> Result<u32, CfgError> {
    a.get_where(i, |index: u32| index <= 511, "a chirp index from 0 to 511")
}

fn parse_chirp(a: &Args) -> Result<ChirpCfg, CfgError> {
    let start_idx = chirp_index(a, 0)?;
    let end_idx = chirp_index(a, 1)?;
    if start_idx > end_idx {
        return Err(a.at.error(CfgErrorKind::ReversedRange {
            start: start_idx,
            end: end_idx,
        }));
    }
    let tx_enable_mask = a.get_where(7, |m: u32| m <= 3, "a bitmask of TX1..TX2 (1 to 3)")?;
    if tx_enable_mask == 0 {
        return Err(a.at.error(CfgErrorKind::NoTx {
            mask_name: "txEnable",
        }));
    }
    if tx_enable_mask.count_ones() > 1 {
        return Err(a.at.error(CfgErrorKind::MultipleTx {
            mask: tx_enable_mask,
        }));
    }
    Ok(ChirpCfg {
        start_idx,
        end_idx,
        profile_id: a.get_in(2, &limits::PROFILE_ID)?,
        start_freq_var_mhz: a.get_in(3, &limits::START_FREQ_VAR_MHZ)?,
        freq_slope_var_khz_per_us: a.get_in(4, &limits::FREQ_SLOPE_VAR_KHZ_PER_US)?,
        idle_time_var_us: a.get_in(5, &limits::TIME_VAR_US)?,
        adc_start_time_var_us: a.get_in(6, &limits::TIME_VAR_US)?,
        tx_enable_mask,
    })
}

fn parse_frame(a: &Args) -> Result<FrameCfg, CfgError> {
    let chirp_start_idx = chirp_index(a, 0)?;
    let chirp_end_idx = chirp_index(a, 1)?;
    if chirp_start_idx > chirp_end_idx {
        return Err(a.at.error(CfgErrorKind::ReversedRange {
            start: chirp_start_idx,
            end: chirp_end_idx,
        }));
    }
    Ok(FrameCfg {
        chirp_start_idx,
        chirp_end_idx,
        num_loops: a.get_in(2, &limits::NUM_LOOPS)?,
        num_frames: a.get_in(3, &limits::NUM_FRAMES)?,
        frame_periodicity_ms: a.get_in(4, &limits::FRAME_PERIODICITY_MS)?,
        trigger_select: a.get_where(
            5,
            |t: u32| t == 1 || t == 2,
            "1 (software) or 2 (hardware)",
        )?,
        frame_trigger_delay_ms: a.get_in(6, &limits::FRAME_TRIGGER_DELAY_MS)?,
    })
}

fn parse_channels(a: &Args) -> Result<ChannelCfg, CfgError> {
    let rx_enable_mask = a.get_where(0, |m: u32| m <= 15, "a bitmask of RX1..RX4 (1 to 15)")?;
    if rx_enable_mask == 0 {
        return Err(a.at.error(CfgErrorKind::NoRx));
    }
    let tx_enable_mask = a.get_where(1, |m: u32| m <= 3, "a bitmask of TX1..TX2 (1 to 3)")?;
    if tx_enable_mask == 0 {
        return Err(a.at.error(CfgErrorKind::NoTx {
            mask_name: "txChannelEn",
        }));
    }
    Ok(ChannelCfg {
        rx_enable_mask,
        tx_enable_mask,
        cascading: a.get_where(2, |c: u32| c == 0, "0 (single chip)")?,
    })
}

fn parse_adc(a: &Args) -> Result<AdcCfg, CfgError> {
    let bits = match a.get::<u32>(0)? {
        0 => AdcBits::Bits12,
        1 => AdcBits::Bits14,
        2 => AdcBits::Bits16,
        _ => return Err(a.invalid(0, "0 (12 bit), 1 (14 bit) or 2 (16 bit)")),
    };
    let output_fmt = match a.get::<u32>(1)? {
        0 => AdcOutputFmt::Real,
        1 => AdcOutputFmt::Complex1x,
        2 => AdcOutputFmt::Complex2x,
        _ => return Err(a.invalid(1, "0 (real), 1 (complex 1x) or 2 (complex 2x)")),
    };
    Ok(AdcCfg { bits, output_fmt })
}

fn parse_adcbuf(a: &Args) -> Result<AdcBufCfg, CfgError> {
    let flag = |i, expected| a.get_where(i, |v: u32| v <= 1, expected).map(|v| v == 1);
    Ok(AdcBufCfg {
        sub_frame_idx: a.get_in(0, &limits::SUB_FRAME_IDX)?,
        output_complex: !flag(1, "0 (complex) or 1 (real)")?,
        sample_swap: flag(2, "0 (I low, Q high) or 1 (Q low, I high)")?,
        interleaved: !flag(3, "0 (interleaved) or 1 (non-interleaved)")?,
        chirp_threshold: a.get_in(4, &limits::CHIRP_THRESHOLD)?,
    })
}

fn parse_compensation(a: &Args) -> Result<RangeBiasRxPhaseComp, CfgError> {
    let mut comp = RangeBiasRxPhaseComp {
        range_bias_m: a.get_in(0, &limits::RANGE_BIAS_M)?,
        ..RangeBiasRxPhaseComp::default()
    };
    for (k, gain) in comp.rx_channel_phase.iter_mut().enumerate() {
        *gain = Complex::new(
            a.get_in(1 + 2 * k, &limits::RX_PHASE_Q15)?,
            a.get_in(2 + 2 * k, &limits::RX_PHASE_Q15)?,
        );
    }
    Ok(comp)
}

#[cfg(test)]
mod tests;
