//! Errors and warnings of [`RadarConfig::parse`](super::RadarConfig::parse).

use std::fmt;

/// Why a `.cfg` text was rejected, with where it happened.
///
/// Displays as `FILE:LINE: COMMAND: WHAT`, e.g.
/// `config/x.cfg:7: profileCfg: expected 14 arguments, found 13`; the line is
/// left out when the problem is the absence of a command (`config/x.cfg:
/// frameCfg: missing ...`).
#[derive(Debug, Clone, PartialEq)]
pub struct CfgError {
    /// The file name the caller passed to `parse`.
    pub file: String,
    /// 1-based line number of the offending command, `None` when the file as a
    /// whole lacks something.
    pub line: Option<usize>,
    /// The command the problem belongs to (`profileCfg`, `frameCfg`, ...).
    pub command: &'static str,
    /// What was wrong and what was expected.
    pub kind: CfgErrorKind,
}

impl fmt::Display for CfgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": {}: {}", self.command, self.kind)
    }
}

impl std::error::Error for CfgError {}

/// What kind of number an argument must be; part of [`CfgErrorKind::NotANumber`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NumberKind {
    /// A finite decimal number such as `57.14` or `-5`.
    Real,
    /// A whole number `>= 0`, such as an index, a count or a bitmask.
    Unsigned,
    /// A whole number that may be negative, such as a sub-frame index of `-1`.
    Signed,
}

impl fmt::Display for NumberKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Real => "a number",
            Self::Unsigned => "a non-negative integer",
            Self::Signed => "an integer",
        })
    }
}

/// The problems a configuration can have; see [`CfgError`] for the location.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CfgErrorKind {
    /// The command has the wrong number of arguments.
    #[error("expected {} arguments, found {found}", expected_count(*.min, *.max))]
    ArgCount {
        /// Fewest arguments the command takes.
        min: usize,
        /// Most arguments the command takes.
        max: usize,
        /// Arguments on the line.
        found: usize,
    },
    /// An argument does not parse as the kind of number it must be.
    #[error("argument {index} ({name}) \"{text}\" is not {expected}")]
    NotANumber {
        /// 1-based position after the command name.
        index: usize,
        /// The argument's name in TI's documentation, with its unit.
        name: &'static str,
        /// The argument as written.
        text: String,
        /// What it must be.
        expected: NumberKind,
    },
    /// An argument is NaN or infinite (or overflows to infinity).
    #[error("argument {index} ({name}) \"{text}\" is not a finite number")]
    NotFinite {
        /// 1-based position after the command name.
        index: usize,
        /// The argument's name in TI's documentation, with its unit.
        name: &'static str,
        /// The argument as written.
        text: String,
    },
    /// An argument is a number, but not one the host or the device accepts.
    #[error("argument {index} ({name}) is {text}, expected {expected}")]
    InvalidValue {
        /// 1-based position after the command name.
        index: usize,
        /// The argument's name in TI's documentation, with its unit.
        name: &'static str,
        /// The argument as written.
        text: String,
        /// The accepted values.
        expected: &'static str,
    },
    /// A required command is absent from the file.
    #[error("missing; the file needs at least one {0} line")]
    Missing(&'static str),
    /// A command that may appear once appears again.
    #[error("given again; the first one is on line {first_line}, expected one per file")]
    Duplicate {
        /// Line of the first occurrence.
        first_line: usize,
    },
    /// A second profileCfg defines a profile id that is already defined.
    #[error("profile {profile_id} is already defined on line {first_line}")]
    DuplicateProfile {
        /// The profile id defined twice.
        profile_id: u32,
        /// Line of the first definition.
        first_line: usize,
    },
    /// A chirpCfg names a profile id no profileCfg defines.
    #[error("profileId {profile_id} is not defined by any profileCfg")]
    UnknownProfile {
        /// The undefined profile id.
        profile_id: u32,
    },
    /// A start index is above its end index (chirpCfg or frameCfg).
    #[error("start index {start} is above end index {end}")]
    ReversedRange {
        /// The start index.
        start: u32,
        /// The end index.
        end: u32,
    },
    /// Two chirpCfg lines define the same chirp index.
    #[error("chirp {index} is already defined on line {first_line}")]
    ChirpOverlap {
        /// The chirp index defined twice.
        index: u32,
        /// Line of the chirpCfg that defined it first.
        first_line: usize,
    },
    /// The frame uses a chirp index that no chirpCfg defines.
    #[error("chirp {index} of the frame ({start}..={end}) is not defined by any chirpCfg")]
    ChirpNotDefined {
        /// The undefined chirp index.
        index: u32,
        /// frameCfg's chirpStartIdx.
        start: u32,
        /// frameCfg's chirpEndIdx.
        end: u32,
    },
    /// The frame's chirps use more than one profile; the host processes every
    /// chirp of a frame with one set of parameters.
    #[error("the frame's chirps use profiles {first} and {other}, expected one profile per frame")]
    MixedProfiles {
        /// Profile of the frame's first chirp.
        first: u32,
        /// A different profile used by a later chirp.
        other: u32,
    },
    /// The ADC samples for longer than the ramp lasts.
    #[error(
        "ADC sampling window adcStartTime + numAdcSamples/digOutSampleRate = {window_end_us:.3} us \
         ends after rampEndTime {ramp_end_us} us"
    )]
    SamplingWindow {
        /// adcStartTime + N_s / f_s, µs.
        window_end_us: f64,
        /// rampEndTime, µs.
        ramp_end_us: f64,
    },
    /// The ramp leaves the 76–81 GHz band of the chip.
    #[error("the ramp sweeps {start_ghz} to {end_ghz:.3} GHz, expected inside 76 to 81 GHz")]
    SweepOutOfBand {
        /// startFreq, GHz.
        start_ghz: f64,
        /// startFreq + slope · rampEndTime, GHz.
        end_ghz: f64,
    },
    /// channelCfg enables no receiver.
    #[error("rxChannelEn enables no receiver, expected a bitmask of RX1..RX4 (1 to 15)")]
    NoRx,
    /// channelCfg or a chirpCfg enables no transmitter.
    #[error("{mask_name} enables no transmitter, expected a bitmask of TX1..TX2 (1 to 3)")]
    NoTx {
        /// `txChannelEn` (channelCfg) or `txEnable` (chirpCfg).
        mask_name: &'static str,
    },
    /// A chirp enables more than one transmitter; TDM MIMO (k = 4·tx + rx)
    /// needs exactly one per chirp.
    #[error(
        "txEnable {mask} enables more than one transmitter, expected one per chirp (TDM MIMO)"
    )]
    MultipleTx {
        /// The chirp's txEnable bitmask.
        mask: u32,
    },
    /// A chirp enables a transmitter that channelCfg leaves disabled.
    #[error("txEnable {chirp_mask} uses a transmitter that channelCfg txChannelEn {channel_mask} disables")]
    TxNotEnabled {
        /// The chirp's txEnable bitmask.
        chirp_mask: u32,
        /// channelCfg's txChannelEn bitmask.
        channel_mask: u32,
    },
    /// The frame period is shorter than the frame's chirps take.
    #[error(
        "framePeriodicity {period_ms} ms is shorter than the {needed_ms:.3} ms \
         its {chirps} chirps of {chirp_period_us} us need"
    )]
    FramePeriodTooShort {
        /// framePeriodicity, ms.
        period_ms: f64,
        /// chirps per frame · T_ch, ms.
        needed_ms: f64,
        /// Chirps per frame.
        chirps: u32,
        /// T_ch = idleTime + rampEndTime, µs.
        chirp_period_us: f64,
    },
}

fn expected_count(min: usize, max: usize) -> String {
    if min == max {
        min.to_string()
    } else {
        format!("{min} or {max}")
    }
}

/// Something the host noticed but does not reject, such as a command it
/// passes to the device without interpreting it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CfgWarning {
    /// 1-based line number.
    pub line: usize,
    /// The command name as written.
    pub command: String,
    /// What the host does with it, or what to look at.
    pub message: String,
}

impl fmt::Display for CfgWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}: {}", self.line, self.command, self.message)
    }
}
