//! DimRad's master-controller part (paper Sec. II-C, II-D): from a radar
//! frame's target list and the IMU to the stair's depth and height.
//!
//! - [`inclination`]: γ, its rate and the gait phase from accelerometer and
//!   gyroscope; γ at any radar frame's time from a bounded history.
//! - [`odometry`]: the radar's advance over the ground, dead-reckoned from
//!   the IMU between stances.
//! - [`corners`]: the IMU correction θᵗ = γ + θ, Cartesian corners, and the
//!   search for a pair of consecutive stair corners.
//! - [`network`]: the 6 → 16 → 8 → 2 enhancement network, its model file,
//!   and allocation-free inference; [`training`]: Adam on mean squared error.
//! - [`staircase`]: the staircase model fitted to every corner of a frame.
//! - [`tracking`]: one track per staircase over an approach (the fused
//!   estimate), with σ; its depth and height are Huber estimates over a
//!   sliding window (`robust_window`).
//! - [`pipeline`]: the per-frame chain the live worker and `dimrad replay`
//!   share.
//! - [`settings`]: range checks of these settings.
//!
//! Everything per frame works on preallocated, fixed-size data.

pub mod corners;
pub mod inclination;
pub mod network;
pub mod odometry;
pub mod pipeline;
mod robust_window;
pub mod settings;
pub mod staircase;
pub mod tracking;
pub mod training;

/// A stair's depth and height, cm.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StairDimensions {
    /// Horizontal distance between consecutive corners (the going), cm.
    pub depth_cm: f32,
    /// Vertical distance between consecutive corners (the rise), cm.
    pub height_cm: f32,
}
