//! The IMU sample every part of DimRad exchanges (conventions §3.4).

/// One IMU sample in the sensor frame: x forward along the radar boresight,
/// y left, z up.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Time on the radar frames' clock, s (0 = start of radar frame 0).
    pub t_s: f64,
    /// Specific force (ax, ay, az), m/s²: at rest and level az ≈ +9.81, and
    /// at rest γ = atan2(ax, az).
    pub accel_mps2: [f32; 3],
    /// Angular rate (gx, gy, gz), rad/s, right-handed about the sensor axes:
    /// a nose-up pitch rate is negative gy (dγ/dt = −gy).
    pub gyro_radps: [f32; 3],
}
