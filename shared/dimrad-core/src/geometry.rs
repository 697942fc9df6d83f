//! The sensor-frame conventions that every part of DimRad shares.
//!
//! The chip reports UART points in its own frame: x along its antenna array,
//! y along the boresight. Mounted as DimRad mounts it (chip +x up), the
//! array is vertical, so the chip's "azimuth" is an elevation in the world:
//! θ = atan2(x, y), positive toward +z of the sensor frame (up), and
//! r = |(x, y, z)|.
//!
//! ```
//! use dimrad_core::geometry::{chip_point_to_polar, BoardOrientation};
//!
//! let target = chip_point_to_polar([1.0, 1.0, 0.0], BoardOrientation::ChipXUp);
//! assert!((target.range_m - 2f32.sqrt()).abs() < 1e-6);
//! assert!((target.angle_rad.to_degrees() - 45.0).abs() < 1e-4);
//! ```

/// How the radar board is mounted on the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoardOrientation {
    /// The chip's +x points up (the default mount).
    #[default]
    ChipXUp,
    /// The board is mounted the other way up: the chip's +x points down.
    ChipXDown,
}

/// A target in the radar's polar coordinates: range and angle of arrival θ
/// in the boresight–up plane, before any IMU correction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PolarTarget {
    /// Distance from the radar in metres.
    pub range_m: f32,
    /// Angle of arrival from the boresight in radians, positive up.
    pub angle_rad: f32,
}

/// One detection of the radar, as the DSP chain (or the chip's point cloud)
/// reports it: range and angle of arrival in the chip frame, before any IMU
/// correction, with its strength.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RadarTarget {
    /// Distance from the radar in metres.
    pub range_m: f32,
    /// Angle of arrival from the boresight in radians, positive up.
    pub angle_rad: f32,
    /// Received power in dB (arbitrary but consistent reference).
    pub power_db: f32,
    /// Power over the local noise estimate, dB.
    pub snr_db: f32,
}

/// Converts a point in the chip's frame (metres) to range and angle.
pub fn chip_point_to_polar(xyz_m: [f32; 3], orientation: BoardOrientation) -> PolarTarget {
    let [x, y, z] = xyz_m;
    let up = match orientation {
        BoardOrientation::ChipXUp => x,
        BoardOrientation::ChipXDown => -x,
    };
    PolarTarget {
        range_m: (x * x + y * y + z * z).sqrt(),
        angle_rad: up.atan2(y),
    }
}

/// The point in the chip's frame (metres) at `range_m` and angle of arrival
/// `angle_rad` in the boresight–array plane: the inverse of
/// [`chip_point_to_polar`] for points off the cross axis (z = 0), which is
/// how a chip reports what its one angle dimension resolves.
///
/// ```
/// use dimrad_core::geometry::{chip_point_to_polar, polar_to_chip_point, BoardOrientation};
///
/// let xyz = polar_to_chip_point(2.0, 0.3, BoardOrientation::ChipXUp);
/// let back = chip_point_to_polar(xyz, BoardOrientation::ChipXUp);
/// assert!((back.range_m - 2.0).abs() < 1e-6 && (back.angle_rad - 0.3).abs() < 1e-6);
/// ```
pub fn polar_to_chip_point(
    range_m: f32,
    angle_rad: f32,
    orientation: BoardOrientation,
) -> [f32; 3] {
    let (sin, cos) = angle_rad.sin_cos();
    let up = range_m * sin;
    let x = match orientation {
        BoardOrientation::ChipXUp => up,
        BoardOrientation::ChipXDown => -up,
    };
    [x, range_m * cos, 0.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polar_to_chip_point_inverts_chip_point_to_polar_for_both_mounts() {
        for orientation in [BoardOrientation::ChipXUp, BoardOrientation::ChipXDown] {
            for angle_deg in [-60.0f32, -10.0, 0.0, 25.0] {
                let xyz = polar_to_chip_point(3.5, angle_deg.to_radians(), orientation);
                let back = chip_point_to_polar(xyz, orientation);
                assert!((back.range_m - 3.5).abs() < 1e-5);
                assert!((back.angle_rad.to_degrees() - angle_deg).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn a_point_on_the_boresight_has_zero_angle() {
        let target = chip_point_to_polar([0.0, 2.0, 0.0], BoardOrientation::ChipXUp);
        assert_eq!(target.range_m, 2.0);
        assert_eq!(target.angle_rad, 0.0);
    }

    #[test]
    fn chip_x_up_means_positive_angle_for_positive_x() {
        let up = chip_point_to_polar([0.5, 1.0, 0.0], BoardOrientation::ChipXUp);
        let flipped = chip_point_to_polar([0.5, 1.0, 0.0], BoardOrientation::ChipXDown);
        assert!(up.angle_rad > 0.0);
        assert_eq!(flipped.angle_rad, -up.angle_rad);
        assert_eq!(flipped.range_m, up.range_m);
    }

    #[test]
    fn range_includes_the_cross_axis() {
        let target = chip_point_to_polar([0.0, 3.0, 4.0], BoardOrientation::ChipXUp);
        assert_eq!(target.range_m, 5.0);
    }
}
