"""Stair events of a running DimRad system, as typed Python objects.

:class:`StairEvents` subscribes to ``{prefix}/stairs/events`` over iceoryx2
shared memory, as the Rust client (``shared/dimrad-client``) does: blocking
with a timeout, non-blocking, or as an iterator. Each sample is copied out
of shared memory, checked against this package's layout version and turned
into a :class:`StairEvent`.
"""

import math
import time
from dataclasses import dataclass
from typing import Iterator, Optional, Tuple

import iceoryx2 as iox

from .layout import (
    GAIT_PHASE_NAMES,
    LAYOUT_VERSION,
    LAYOUT_VERSION_KEY,
    STATUS_NAMES,
    TRACK_STATUS_NAMES,
    RawStairEvent,
)

#: Depth and height of a stair estimate, cm.
Dimensions = Tuple[float, float]


class LayoutVersionError(RuntimeError):
    """The running system's events have another layout than this package's."""


@dataclass(frozen=True)
class StairEvent:
    """One radar frame's stair event (the fields of ``dimrad run --json``;
    ``None`` where the event has no value)."""

    #: The system's radar frame index.
    frame: int
    #: Acquisition time on the chain's clock, s.
    t_s: float
    #: ``no_stairs``, ``stairs``, ``low_confidence`` or ``sensor_fault``.
    status: str
    #: ``stance``, ``swing`` or ``unknown``.
    gait_phase: str
    #: The tibia inclination γ at the frame, degrees.
    gamma_deg: Optional[float]
    #: The radar's height above the floor, cm.
    radar_height_cm: Optional[float]
    #: The paper's corner-pair estimate.
    initial: Optional[Dimensions]
    #: The network-corrected estimate.
    enhanced: Optional[Dimensions]
    #: The tracked estimate over the approach.
    fused: Optional[Dimensions]
    #: The frame's staircase fit (with the track's first riser once the
    #: track confirms it).
    staircase: Optional[Dimensions]
    #: Distance to the first riser, m (only once the track's riser is
    #: confirmed: measured in this frame, or carried by the IMU's advance).
    distance_to_riser_m: Optional[float]
    #: ``none``, ``measured`` or ``tracked_only``.
    track_status: str
    #: Frames in the track.
    track_frames: int
    #: 1σ of the tracked depth, cm.
    depth_sigma_cm: Optional[float]
    #: 1σ of the tracked height, cm.
    height_sigma_cm: Optional[float]
    #: 1σ of the distance to the first riser, m.
    distance_sigma_m: Optional[float]

    @staticmethod
    def from_raw(raw: RawStairEvent) -> "StairEvent":
        """The typed event of a raw one (already copied out of shared memory)."""

        def finite(value: float) -> Optional[float]:
            return value if math.isfinite(value) else None

        gamma_rad = finite(raw.gamma_rad)
        return StairEvent(
            frame=raw.header.frame_index,
            t_s=raw.t_s,
            status=STATUS_NAMES.get(raw.status, "unknown"),
            gait_phase=GAIT_PHASE_NAMES.get(raw.gait_phase, "unknown"),
            gamma_deg=None if gamma_rad is None else math.degrees(gamma_rad),
            radar_height_cm=finite(raw.radar_height_cm),
            initial=raw.initial.get(),
            enhanced=raw.enhanced.get(),
            fused=raw.fused.get(),
            staircase=raw.staircase.get(),
            distance_to_riser_m=finite(raw.distance_to_riser_m),
            track_status=TRACK_STATUS_NAMES.get(raw.track_status, "unknown"),
            track_frames=raw.track_frames,
            depth_sigma_cm=finite(raw.depth_sigma_cm),
            height_sigma_cm=finite(raw.height_sigma_cm),
            distance_sigma_m=finite(raw.distance_sigma_m),
        )


class EventStream:
    """What every source of stair events offers: ``receive``, iteration
    (blocking, event by event) and ``with`` (closed on leaving)."""

    def receive(self, timeout_s: Optional[float] = None) -> Optional[StairEvent]:
        """The next event, or ``None`` after ``timeout_s`` (``None``: wait)."""
        raise NotImplementedError

    def close(self) -> None:
        """Releases what the stream holds."""
        raise NotImplementedError

    def __iter__(self) -> Iterator[StairEvent]:
        """Every event, as it arrives (blocking)."""
        while True:
            event = self.receive()
            if event is not None:
                yield event

    def __enter__(self):
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


class StairEvents(EventStream):
    """The stair events of the system running with ``prefix``.

    ``iceoryx2_config`` is the system's iceoryx2 settings file
    (``config/iceoryx2.toml`` of the repository; iceoryx2's defaults when
    ``None``). Opening waits up to ``wait_s`` for the system to create the
    service, and fails with :class:`LayoutVersionError` when it carries
    another layout version.
    """

    def __init__(
        self,
        prefix: str = "dimrad",
        iceoryx2_config: Optional[str] = None,
        wait_s: float = 10.0,
    ):
        if iceoryx2_config is None:
            config = iox.config.default()
        else:
            config = iox.config.from_file(iox.FilePath.new(iceoryx2_config))
        self._node = iox.NodeBuilder.new().config(config).create(iox.ServiceType.Ipc)
        self._service = self._open(f"{prefix}/stairs/events", wait_s)
        self._check_service_version()
        self._subscriber = self._service.subscriber_builder().create()
        self._event_service = (
            self._node.service_builder(iox.ServiceName.new(f"{prefix}/stairs/events/event"))
            .event()
            .open()
        )
        self._listener = self._event_service.listener_builder().create()

    def _open(self, name: str, wait_s: float):
        # A consumer never creates the service: only the system writes its
        # layout version.
        service_name = iox.ServiceName.new(name)
        deadline = time.monotonic() + wait_s
        while True:
            try:
                return self._node.service_builder(service_name).publish_subscribe(
                    RawStairEvent
                ).open()
            except iox.PublishSubscribeOpenError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.05)

    def _check_service_version(self) -> None:
        key = iox.AttributeKey.new(LAYOUT_VERSION_KEY)
        for value in self._service.attributes.key_values(key):
            if value.to_string() != str(LAYOUT_VERSION):
                raise LayoutVersionError(
                    f"the running system's stair events have layout version "
                    f"{value.to_string()}, this package reads version {LAYOUT_VERSION}"
                )

    def try_receive(self) -> Optional[StairEvent]:
        """The oldest event not yet taken, or ``None`` at once if there is none."""
        sample = self._subscriber.receive()
        if sample is None:
            return None
        # Copy out of shared memory, then release the sample.
        raw = RawStairEvent.from_buffer_copy(sample.payload().contents)
        sample.delete()
        if raw.header.layout_version != LAYOUT_VERSION:
            raise LayoutVersionError(
                f"an event of layout version {raw.header.layout_version} arrived, "
                f"this package reads version {LAYOUT_VERSION}"
            )
        return StairEvent.from_raw(raw)

    def receive(self, timeout_s: Optional[float] = None) -> Optional[StairEvent]:
        """The next event, waiting for it at most ``timeout_s`` (for ever when
        ``None``); ``None`` if none came in time."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            event = self.try_receive()
            if event is not None:
                return event
            left_s = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
            if left_s <= 0:
                return None
            self._listener.timed_wait(iox.Duration.from_millis(max(1, int(left_s * 1000))))

    def close(self) -> None:
        """Releases the subscriber and the node."""
        for name in ("_listener", "_event_service", "_subscriber", "_service", "_node"):
            if hasattr(self, name):
                delattr(self, name)


__all__ = ["Dimensions", "EventStream", "LayoutVersionError", "StairEvent", "StairEvents"]
