//! DimRad's bottom layer: pure algorithms and codecs with no I/O of their own.
//!
//! Every process of the system (radar reader, DSP worker, the `dimrad` CLI) and
//! every test and benchmark uses these pieces; the processes own the ports,
//! sockets and files and hand bytes to the codecs here.
//!
//! - [`radar_config`]: a TI mmWave CLI `.cfg` parsed into a typed configuration,
//!   with the derived radar parameters (range resolution, maximum range, ...).
//! - [`tlv`]: the mmWave SDK demo's UART data-port frames: a streaming,
//!   resynchronising, allocation-free decoder and an encoder for SDK 2.x and 3.x.
//! - [`dca1000`]: raw ADC frames as the DCA1000 EVM records and streams them.
//! - [`wt901`]: the WitMotion WT901 serial IMU protocol.
//! - [`geometry`]: the sensor-frame conventions (chip points to range/angle).
//! - [`imu`]: the IMU sample type.
//! - [`settings`]: range checks of settings with errors naming the key.

pub mod clock;
pub mod dca1000;
pub mod geometry;
pub mod imu;
pub mod radar_config;
pub mod settings;
pub mod tlv;
pub mod wt901;
