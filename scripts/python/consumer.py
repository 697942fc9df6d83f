"""A DimRad stair-event consumer in Python, using the iceoryx2 package.

Usage: python consumer.py [--prefix dimrad] [--iceoryx2-config config/iceoryx2.toml]
                          [--count N] [--timeout-s S] [--json]

Prints one line per event; with --count, exits 0 once N events arrived and
1 if they did not within --timeout-s.
"""

import argparse
import json
import math
import sys
import time

import iceoryx2 as iox

from stair_event import (
    GAIT_PHASE_NAMES,
    LAYOUT_VERSION,
    LAYOUT_VERSION_KEY,
    STATUS_NAMES,
    TRACK_STATUS_NAMES,
    StairEvent,
)


def open_service(node, prefix: str, wait_s: float):
    """Opens `{prefix}/stairs/events`, waiting up to `wait_s` for the system
    to create it (a consumer never creates it: the system's services carry
    the layout version, which only the Rust side writes)."""
    name = iox.ServiceName.new(f"{prefix}/stairs/events")
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return node.service_builder(name).publish_subscribe(StairEvent).open()
        except iox.PublishSubscribeOpenError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.05)


def open_events(prefix: str, config_path: str, wait_s: float):
    """The node, subscriber and wake-up listener of `{prefix}/stairs/events`."""
    config = iox.config.from_file(iox.FilePath.new(config_path))
    node = iox.NodeBuilder.new().config(config).create(iox.ServiceType.Ipc)
    service = open_service(node, prefix, wait_s)
    check_version(service)
    subscriber = service.subscriber_builder().create()
    event_service = (
        node.service_builder(iox.ServiceName.new(f"{prefix}/stairs/events/event"))
        .event()
        .open()
    )
    listener = event_service.listener_builder().create()
    return node, service, subscriber, event_service, listener


def check_version(service) -> None:
    """Fails clearly when the running system has another event layout."""
    key = iox.AttributeKey.new(LAYOUT_VERSION_KEY)
    for value in service.attributes.key_values(key):
        if value.to_string() != str(LAYOUT_VERSION):
            sys.exit(
                f"the running system's stair events have layout version {value.to_string()}, "
                f"this consumer mirrors version {LAYOUT_VERSION}: update stair_event.py"
            )


def as_dict(event: StairEvent) -> dict:
    """The event's main fields as plain Python values."""

    def finite(value):
        return value if math.isfinite(value) else None

    return {
        "frame": event.header.frame_index,
        "t_s": event.t_s,
        "status": STATUS_NAMES.get(event.status, "unknown"),
        "gait_phase": GAIT_PHASE_NAMES.get(event.gait_phase, "unknown"),
        "gamma_deg": None if finite(event.gamma_rad) is None else math.degrees(event.gamma_rad),
        "initial": event.initial.get(),
        "enhanced": event.enhanced.get(),
        "fused": event.fused.get(),
        "distance_to_riser_m": finite(event.distance_to_riser_m),
        "staircase": event.staircase.get(),
        "track_status": TRACK_STATUS_NAMES.get(event.track_status, "unknown"),
        "depth_sigma_cm": finite(event.depth_sigma_cm),
        "height_sigma_cm": finite(event.height_sigma_cm),
        "distance_sigma_m": finite(event.distance_sigma_m),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prefix", default="dimrad")
    parser.add_argument("--iceoryx2-config", default="config/iceoryx2.toml")
    parser.add_argument("--count", type=int, default=0)
    parser.add_argument("--timeout-s", type=float, default=0.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    _node, _service, subscriber, _event_service, listener = open_events(
        args.prefix, args.iceoryx2_config, args.timeout_s or 10.0
    )
    start = time.monotonic()
    received = 0
    while args.count == 0 or received < args.count:
        if args.timeout_s and time.monotonic() - start > args.timeout_s:
            print(f"only {received} of {args.count} events arrived", file=sys.stderr)
            return 1
        listener.timed_wait(iox.Duration.from_millis(100))
        while True:
            sample = subscriber.receive()
            if sample is None:
                break
            # Copy out of shared memory, then release the sample.
            event = StairEvent.from_buffer_copy(sample.payload().contents)
            sample.delete()
            if event.header.layout_version != LAYOUT_VERSION:
                sys.exit(f"an event of layout version {event.header.layout_version} arrived")
            received += 1
            fields = as_dict(event)
            if args.json:
                print(json.dumps(fields), flush=True)
            else:
                fused = fields["fused"]
                fused_text = "—" if fused is None else f"{fused[0]:.1f} × {fused[1]:.1f} cm"
                print(f"frame {fields['frame']:>5} {fields['status']:<14} fused {fused_text}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
