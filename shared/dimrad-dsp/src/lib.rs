//! DimRad's radar signal processing (the paper's DSP subsystem, Sec. II-B):
//! one raw ADC cube in, the stationary targets (range, angle of arrival,
//! power) out. Pure computation, no I/O; built once, then allocation-free
//! per frame.
//!
//! The chain, stage by stage, each in its own module:
//! 1. [`stationary`]: the zero-Doppler slice = the coherent sum over the
//!    loops per TX slot (optionally rotated to follow the host's velocity);
//!    or, for diagnostics, the full range–Doppler map;
//! 2. [`range_fft`]: window × RX-phase compensation, zero padding, FFT, per
//!    virtual channel ([`window`] makes the window);
//! 3. accumulation over the virtual channels (non-coherent power sum) and
//!    [`cfar`] on that range profile, peaks only, [`interp`] for sub-bin range;
//! 4. [`angle`]: a zero-padded angle FFT over the virtual channels at each
//!    detected range bin, peak search over the noise, sub-bin angle, after
//!    [`tdm`] has removed the phase step that the motion puts between the
//!    transmitters' chirps (measured at that bin from the loops' halves);
//! 5. [`targets`]: a fixed-capacity list, strongest first.
//!
//! [`DspChain`] composes them; [`DspConfig`] holds every threshold and size.
//! Signs and frames follow the conventions: channel k = 4·tx + rx sees
//! +π·k·sin θ, θ positive up; ranges use the SDK's c = 3e8 m/s.

pub mod angle;
pub mod cfar;
mod chain;
pub mod config;
mod detect;
pub mod interp;
pub mod range_fft;
pub mod stationary;
pub mod targets;
pub mod tdm;
pub mod window;

pub use chain::{DiagnosticsOff, DspBuildError, DspChain, RangeAngleMap};
pub use config::DspConfig;
pub use targets::{RadarTarget, TargetList};
