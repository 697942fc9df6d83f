//! One module per decoder.

pub mod cfg;
pub mod dca1000;
pub mod imu_csv;
pub mod model;
pub mod settings;
pub mod tlv;
pub mod wt901;
