//! The memory layout of [`StairEvent`], field by field, for consumers in
//! other languages (the Python consumer's ctypes mirror is checked against
//! it; `dimrad layout` prints it as JSON).
//!
//! ```
//! use dimrad_client::layout::stair_event_layout;
//!
//! let layout = stair_event_layout();
//! assert_eq!(layout.type_name, "dimrad.StairEvent");
//! let covered: usize = layout.fields.iter().map(|f| f.size).sum();
//! assert_eq!(covered, layout.size); // no padding, no field left out
//! ```

use core::mem::{align_of, offset_of, size_of};

use dimrad_ipc::events::StairEvent;
use dimrad_ipc::payload::Payload;

/// One leaf field: its dotted path, byte offset, size and scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// Dotted path, e.g. `initial.depth_cm`.
    pub name: &'static str,
    /// Byte offset from the start of the event.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
    /// Scalar type (`u32`, `f32`, `u64`, `f64`; `u64[6]` for the stamps).
    pub kind: &'static str,
}

/// The whole type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeLayout {
    /// iceoryx2 type name.
    pub type_name: &'static str,
    /// [`Payload::LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `size_of`.
    pub size: usize,
    /// `align_of`.
    pub alignment: usize,
    /// Every leaf field in offset order.
    pub fields: Vec<FieldLayout>,
}

macro_rules! fields {
    ($ty:ty; $($($part:ident).+ : $kind:literal, $size:expr;)+) => {
        vec![$(FieldLayout {
            name: stringify!($($part).+),
            offset: offset_of!($ty, $($part).+),
            size: $size,
            kind: $kind,
        }),+]
    };
}

/// The layout of [`StairEvent`] in this build.
pub fn stair_event_layout() -> TypeLayout {
    let mut fields = fields![StairEvent;
        header.layout_version: "u32", 4;
        header.source: "u32", 4;
        header.sequence: "u64", 8;
        header.frame_index: "u64", 8;
        header.t_ns: "u64", 8;
        header.trace.stamps_ns: "u64[6]", 48;
        radar_sequence: "u64", 8;
        frame_period_ns: "u64", 8;
        t_s: "f64", 8;
        status: "u32", 4;
        gait_phase: "u32", 4;
        imu_fault: "u32", 4;
        corners_valid: "u32", 4;
        gamma_rad: "f32", 4;
        gamma_rate_radps: "f32", 4;
        radar_height_cm: "f32", 4;
        distance_to_riser_m: "f32", 4;
        target_count: "u32", 4;
        targets_dropped: "u32", 4;
        initial.depth_cm: "f32", 4;
        initial.height_cm: "f32", 4;
        initial.valid: "u32", 4;
        enhanced.depth_cm: "f32", 4;
        enhanced.height_cm: "f32", 4;
        enhanced.valid: "u32", 4;
        fused.depth_cm: "f32", 4;
        fused.height_cm: "f32", 4;
        fused.valid: "u32", 4;
        lower.range_m: "f32", 4;
        lower.elevation_rad: "f32", 4;
        lower.x_m: "f32", 4;
        lower.y_m: "f32", 4;
        lower.power_db: "f32", 4;
        upper.range_m: "f32", 4;
        upper.elevation_rad: "f32", 4;
        upper.x_m: "f32", 4;
        upper.y_m: "f32", 4;
        upper.power_db: "f32", 4;
        radar_missing_bytes: "u32", 4;
        radar_fault: "u32", 4;
        staircase.depth_cm: "f32", 4;
        staircase.height_cm: "f32", 4;
        staircase.valid: "u32", 4;
        staircase_distance_m: "f32", 4;
        staircase_risers: "u32", 4;
        track_status: "u32", 4;
        track_frames: "u32", 4;
        depth_sigma_cm: "f32", 4;
        height_sigma_cm: "f32", 4;
        distance_sigma_m: "f32", 4;
        reserved: "u32", 4;
    ];
    fields.sort_by_key(|field| field.offset);
    TypeLayout {
        // SAFETY: only reads the name the derive macro generated.
        type_name: unsafe { <StairEvent as iceoryx2::prelude::ZeroCopySend>::type_name() },
        layout_version: <StairEvent as Payload>::LAYOUT_VERSION,
        size: size_of::<StairEvent>(),
        alignment: align_of::<StairEvent>(),
        fields,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_tile_the_event_without_gaps() {
        let layout = stair_event_layout();
        let mut next = 0;
        for field in &layout.fields {
            assert_eq!(field.offset, next, "gap or overlap before {}", field.name);
            next += field.size;
        }
        assert_eq!(next, layout.size);
        assert_eq!(layout.alignment, 8);
    }
}
