//! IMU data as it reaches DimRad: the WitMotion WT901 serial protocol and
//! the `imu.csv` recording format (conventions §3.4).
//!
//! - [`Wt901Decoder`]: a streaming, resynchronising, allocation-free decoder
//!   of the WT901's 0x55-framed packets, assembling [`ImuReading`]s in the
//!   DimRad sensor frame; [`encode_wt901_packet`] writes such packets (for the
//!   device emulator and the tests).
//! - [`ImuCsvReader`]: `imu.csv` line by line with errors that name the line
//!   and field; [`write_imu_csv_header`] / [`write_imu_csv_row`] write it.
//!
//! ```
//! use dimrad_core::imu::{encode_wt901_packet, ImuReading, Wt901Decoder, Wt901Mount, Wt901PacketKind};
//!
//! let mut stream = vec![0x00, 0x13]; // garbage before the first packet
//! stream.extend(encode_wt901_packet(Wt901PacketKind::Accel, [0, 0, 2048, 0])); // +1 g on z
//! stream.extend(encode_wt901_packet(Wt901PacketKind::Gyro, [0, -164, 0, 0]));  // ≈ −10 °/s about y
//! let mut decoder = Wt901Decoder::new(Wt901Mount::default());
//! let mut readings = Vec::new();
//! decoder.push(&stream, |reading: &ImuReading| readings.push(*reading));
//! assert_eq!(readings.len(), 1);
//! assert!((readings[0].accel_mps2[2] - 9.80665).abs() < 1e-4);
//! assert!(readings[0].gyro_radps[1] < 0.0); // nose-up pitch rate
//! assert_eq!(decoder.stats().skipped_bytes, 2);
//! ```

mod csv;
mod wt901;

pub use csv::{
    write_imu_csv_header, write_imu_csv_row, CsvSample, ImuCsvError, ImuCsvReader, IMU_CSV_HEADER,
};
pub use wt901::{
    encode_wt901_packet, ImuReading, Wt901Decoder, Wt901Mount, Wt901PacketKind, Wt901Stats,
    WT901_ACCEL_FULL_SCALE_G, WT901_ANGLE_FULL_SCALE_DEG, WT901_GYRO_FULL_SCALE_DPS,
    WT901_PACKET_BYTES, WT901_START_BYTE,
};
