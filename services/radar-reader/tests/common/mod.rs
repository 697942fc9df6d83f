//! Helpers of the reader's integration tests.

#![allow(dead_code)] // each test file uses its own part of the helpers

use dimrad_core::dca1000::{encode_frame, RawCube, RawFrameLayout};
use dimrad_core::radar_config::RadarConfig;
use dimrad_devices::harness::{repo_path, ServiceProcess};
use dimrad_ipc::IpcSettings;
use num_complex::Complex;

pub use dimrad_devices::harness::{receive, subscribe, unique_ipc};

/// Starts `dimrad-radar-reader` with `args`.
pub fn start_reader(ipc: &IpcSettings, args: &[&str]) -> ServiceProcess {
    ServiceProcess::start(env!("CARGO_BIN_EXE_dimrad-radar-reader"), ipc, args)
}

/// The shipped radar configuration.
pub fn shipped_cfg() -> String {
    repo_path("config/iwr1642_dimrad.cfg").display().to_string()
}

/// The raw frame layout of the shipped profile.
pub fn shipped_layout() -> RawFrameLayout {
    let path = shipped_cfg();
    let text = std::fs::read_to_string(&path).unwrap();
    RadarConfig::parse(&text, "cfg")
        .unwrap()
        .raw_frame_layout()
        .unwrap()
}

/// A cube whose every sample identifies frame, position and part.
pub fn test_cube(layout: RawFrameLayout, frame: usize) -> RawCube {
    let mut cube = RawCube::new(layout);
    for (i, sample) in cube.as_mut_slice().iter_mut().enumerate() {
        *sample = Complex::new(
            (i as i16).wrapping_mul(3),
            (frame as i16) * 100 - (i % 97) as i16,
        );
    }
    cube
}

/// `frames` test cubes back to back, `adc_data.bin` format.
pub fn stream_of(layout: RawFrameLayout, frames: usize) -> Vec<u8> {
    let mut stream = vec![0u8; layout.frame_bytes() * frames];
    for (frame, bytes) in stream.chunks_exact_mut(layout.frame_bytes()).enumerate() {
        encode_frame(&test_cube(layout, frame), bytes).unwrap();
    }
    stream
}
