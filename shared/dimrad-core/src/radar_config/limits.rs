//! The xWR16xx's own limits of every value the parser reads, from TI's
//! mmWaveLink (`rlProfileCfg_t`, `rlChirpCfg_t`, `rlFrameCfg_t`,
//! `rlAdcOutCfg_t`) and the mmWave SDK demo's CLI, which converts the
//! `.cfg`'s units into the fields' LSBs: a value outside them is refused
//! naming the line, the argument and the range (docs/sensors.md, "Radar
//! configuration limits"). Times of 10 ns LSB and frame times of 5 ns LSB
//! are bounded by their field widths; the band is the chip's 76–81 GHz.

use core::ops::RangeInclusive;

/// A bound and the sentence that says it in errors.
pub(super) struct Limit<T: 'static> {
    /// The accepted values.
    pub range: RangeInclusive<T>,
    /// What the error says is expected.
    pub expected: &'static str,
}

impl<T> Limit<T> {
    /// The bound `range`, said as `expected`.
    const fn new(range: RangeInclusive<T>, expected: &'static str) -> Limit<T> {
        Limit { range, expected }
    }
}

/// `profileCfg` profileId: four profiles.
pub(super) const PROFILE_ID: Limit<u32> = Limit::new(0..=3, "a profile id from 0 to 3");
/// `profileCfg` idleTime, µs: 19 bits of 10 ns.
pub(super) const IDLE_TIME_US: Limit<f64> = Limit::new(0.0..=5242.87, "0 to 5242.87 µs");
/// `profileCfg` adcStartTime, µs: 12 bits of 10 ns.
pub(super) const ADC_START_TIME_US: Limit<f64> = Limit::new(0.0..=40.95, "0 to 40.95 µs");
/// `profileCfg` rampEndTime, µs: 19 bits of 10 ns (above 0).
pub(super) const RAMP_END_TIME_US: Limit<f64> = Limit::new(0.01..=5242.87, "0.01 to 5242.87 µs");
/// `profileCfg` txOutPower: back-off of 0 to 30 dB.
pub(super) const TX_OUT_POWER: Limit<u32> = Limit::new(0..=30, "a back-off code from 0 to 30 (dB)");
/// `profileCfg` txPhaseShifter: one byte per transmitter.
pub(super) const TX_PHASE_SHIFTER: Limit<u32> = Limit::new(
    0..=0xFF_FFFF,
    "a phase-shifter word from 0 to 16777215 (one byte per TX)",
);
/// `profileCfg` freqSlopeConst, MHz/µs: an up-chirp of at most 100 MHz/µs
/// (±2072 LSB of 48.3 kHz/µs).
pub(super) const FREQ_SLOPE_MHZ_PER_US: Limit<f64> =
    Limit::new(0.001..=100.0, "0.001 to 100 MHz/µs (an up-chirp)");
/// `profileCfg` txStartTime, µs: ±3000 LSB of 10 ns.
pub(super) const TX_START_TIME_US: Limit<f64> = Limit::new(-30.0..=30.0, "-30 to 30 µs");
/// `profileCfg` numAdcSamples: 2 to 1024 per chirp and receiver.
pub(super) const NUM_ADC_SAMPLES: Limit<u32> = Limit::new(2..=1024, "2 to 1024 samples");
/// `profileCfg` digOutSampleRate, ksps: the xWR16xx's 2 to 12.5 Msps.
pub(super) const DIG_OUT_SAMPLE_RATE_KSPS: Limit<u32> =
    Limit::new(2000..=12_500, "2000 to 12500 ksps");
/// `profileCfg` hpfCornerFreq1 and hpfCornerFreq2: two-bit codes.
pub(super) const HPF_CORNER_CODE: Limit<u32> = Limit::new(0..=3, "a corner code from 0 to 3");
/// `profileCfg` rxGain, dB: 24 to 52 in the low six bits (the two high
/// bits of the byte select the RF gain target).
pub(super) const RX_GAIN_DB: Limit<u32> = Limit::new(
    24..=52,
    "24 to 52 dB (low six bits; bits 6-7 the RF gain target)",
);
/// `chirpCfg` startFreqVar, MHz: 23 bits of 3.6 GHz / 2^26 (about 450 MHz).
pub(super) const START_FREQ_VAR_MHZ: Limit<f64> = Limit::new(0.0..=450.0, "0 to 450 MHz");
/// `chirpCfg` freqSlopeVar, kHz/µs: 6 bits of 48.3 kHz/µs.
pub(super) const FREQ_SLOPE_VAR_KHZ_PER_US: Limit<f64> =
    Limit::new(0.0..=3041.0, "0 to 3041 kHz/µs");
/// `chirpCfg` idleTimeVar and adcStartTimeVar, µs: 12 bits of 10 ns.
pub(super) const TIME_VAR_US: Limit<f64> = Limit::new(0.0..=40.95, "0 to 40.95 µs");
/// `frameCfg` numFrames: 16 bits, 0 = until sensorStop.
pub(super) const NUM_FRAMES: Limit<u32> = Limit::new(0..=65_535, "0 (until sensorStop) to 65535");
/// `frameCfg` numLoops: 1 to 255.
pub(super) const NUM_LOOPS: Limit<u32> = Limit::new(1..=255, "1 to 255");
/// `frameCfg` framePeriodicity, ms: 28 bits of 5 ns (1342.18 ms); at
/// least 0.1 ms.
pub(super) const FRAME_PERIODICITY_MS: Limit<f64> =
    Limit::new(0.1..=1_342.177_28, "0.1 to 1342.17728 ms");
/// `frameCfg` frameTriggerDelay, ms: 32 bits of 5 ns.
pub(super) const FRAME_TRIGGER_DELAY_MS: Limit<f64> =
    Limit::new(0.0..=21_474.836_48, "0 to 21474.83648 ms");
/// `adcbufCfg` subFrameIdx: -1 (all) or one of four sub-frames.
pub(super) const SUB_FRAME_IDX: Limit<i32> =
    Limit::new(-1..=3, "-1 (all) or a sub-frame index from 0 to 3");
/// `adcbufCfg` chirpThreshold: chirps per ADC-buffer ping-pong, 0 to 8.
pub(super) const CHIRP_THRESHOLD: Limit<u32> = Limit::new(0..=8, "0 to 8 chirps");
/// `compRangeBiasAndRxChanPhase` rangeBias, m.
pub(super) const RANGE_BIAS_M: Limit<f64> = Limit::new(-10.0..=10.0, "-10 to 10 m");
/// `compRangeBiasAndRxChanPhase` re and im: Q15 fractions.
pub(super) const RX_PHASE_Q15: Limit<f64> = Limit::new(-1.0..=1.0, "-1 to 1 (a Q15 fraction)");
