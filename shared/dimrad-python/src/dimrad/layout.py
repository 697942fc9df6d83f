"""A ctypes mirror of DimRad's StairEvent (shared/dimrad-ipc/src/events.rs).

Layout version 2. :func:`layout_problems` compares its size and every field
offset with what the Rust build reports (``dimrad layout``); the package's
tests run it in CI, so that a change of the Rust type without this file
fails there.
"""

import ctypes

LAYOUT_VERSION = 2
LAYOUT_VERSION_KEY = "dimrad.layout-version"
STAGE_COUNT = 6

STATUS_NAMES = {0: "no_stairs", 1: "stairs", 2: "low_confidence", 3: "sensor_fault"}
TRACK_STATUS_NAMES = {0: "none", 1: "measured", 2: "tracked_only"}
GAIT_PHASE_NAMES = {0: "stance", 1: "swing", 2: "unknown"}


class LatencyTrace(ctypes.Structure):
    """CLOCK_MONOTONIC stamps in ns per pipeline stage (0: not stamped)."""

    _fields_ = [("stamps_ns", ctypes.c_uint64 * STAGE_COUNT)]


class FrameHeader(ctypes.Structure):
    """The header every DimRad payload starts with."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("source", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("frame_index", ctypes.c_uint64),
        ("t_ns", ctypes.c_uint64),
        ("trace", LatencyTrace),
    ]


class StairDimensionsMsg(ctypes.Structure):
    """Depth and height in cm; NaN with valid == 0 when absent."""

    _fields_ = [
        ("depth_cm", ctypes.c_float),
        ("height_cm", ctypes.c_float),
        ("valid", ctypes.c_uint32),
    ]

    def get(self):
        """(depth_cm, height_cm), or None."""
        return (self.depth_cm, self.height_cm) if self.valid else None


class CornerMsg(ctypes.Structure):
    """A stair corner placed with the frame's inclination."""

    _fields_ = [
        ("range_m", ctypes.c_float),
        ("elevation_rad", ctypes.c_float),
        ("x_m", ctypes.c_float),
        ("y_m", ctypes.c_float),
        ("power_db", ctypes.c_float),
    ]


class RawStairEvent(ctypes.Structure):
    """One radar frame's stair event, byte for byte as the Rust type."""

    _fields_ = [
        ("header", FrameHeader),
        ("radar_sequence", ctypes.c_uint64),
        ("frame_period_ns", ctypes.c_uint64),
        ("t_s", ctypes.c_double),
        ("status", ctypes.c_uint32),
        ("gait_phase", ctypes.c_uint32),
        ("imu_fault", ctypes.c_uint32),
        ("corners_valid", ctypes.c_uint32),
        ("gamma_rad", ctypes.c_float),
        ("gamma_rate_radps", ctypes.c_float),
        ("radar_height_cm", ctypes.c_float),
        ("distance_to_riser_m", ctypes.c_float),
        ("target_count", ctypes.c_uint32),
        ("targets_dropped", ctypes.c_uint32),
        ("initial", StairDimensionsMsg),
        ("enhanced", StairDimensionsMsg),
        ("fused", StairDimensionsMsg),
        ("lower", CornerMsg),
        ("upper", CornerMsg),
        ("radar_missing_bytes", ctypes.c_uint32),
        ("radar_fault", ctypes.c_uint32),
        ("staircase", StairDimensionsMsg),
        ("staircase_distance_m", ctypes.c_float),
        ("staircase_risers", ctypes.c_uint32),
        ("track_status", ctypes.c_uint32),
        ("track_frames", ctypes.c_uint32),
        ("depth_sigma_cm", ctypes.c_float),
        ("height_sigma_cm", ctypes.c_float),
        ("distance_sigma_m", ctypes.c_float),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust type."""
        return "dimrad.StairEvent"


def leaf_fields(structure, prefix="", base=0):
    """(dotted name, offset, size) of every leaf field, in offset order."""
    leaves = []
    for name, field_type in structure._fields_:
        descriptor = getattr(structure, name)
        offset = base + descriptor.offset
        if isinstance(field_type, type) and issubclass(field_type, ctypes.Structure):
            leaves.extend(leaf_fields(field_type, f"{prefix}{name}.", offset))
        else:
            leaves.append((f"{prefix}{name}", offset, descriptor.size))
    return sorted(leaves, key=lambda leaf: leaf[1])


def layout_problems(rust: dict) -> list:
    """What differs between this mirror and the Rust type described by
    ``rust`` (the JSON of ``dimrad layout``); empty when they match."""
    mirror = [
        {"name": name, "offset": offset, "size": size}
        for name, offset, size in leaf_fields(RawStairEvent)
    ]
    expected = [
        {"name": f["name"], "offset": f["offset"], "size": f["size"]} for f in rust["fields"]
    ]
    problems = []
    if rust["type_name"] != RawStairEvent.type_name():
        problems.append(f"type name {rust['type_name']} != {RawStairEvent.type_name()}")
    if rust["layout_version"] != LAYOUT_VERSION:
        problems.append(f"layout version {rust['layout_version']} != {LAYOUT_VERSION}")
    if rust["size"] != ctypes.sizeof(RawStairEvent):
        problems.append(f"size {rust['size']} != {ctypes.sizeof(RawStairEvent)}")
    if rust["alignment"] != ctypes.alignment(RawStairEvent):
        problems.append(f"alignment {rust['alignment']} != {ctypes.alignment(RawStairEvent)}")
    if mirror != expected:
        for rust_field, mirror_field in zip(expected, mirror):
            if rust_field != mirror_field:
                problems.append(f"first differing field: Rust {rust_field}, Python {mirror_field}")
                break
        if len(mirror) != len(expected):
            problems.append(f"{len(expected)} fields in Rust, {len(mirror)} in Python")
    return problems
