"""RemoteStairEvents receives a leg's events through its bridge, over
127.0.0.1 only, equal to the leg's own display."""

import json
import os
import pathlib
import socket
import subprocess
import tempfile
import time

import pytest

from dimrad import LayoutVersionError, RemoteStairEvents, StairEvent

REPOSITORY = pathlib.Path(__file__).resolve().parents[3]


def free_port() -> int:
    """A loopback port the kernel just gave out and took back."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture()
def running_bridge(dimrad_bin):
    """`dimrad run --bridge --json` on the simulated sensors, its bridge
    listening on a free loopback port: (endpoint, leg id, a function that
    stops the run and returns its displayed events)."""
    work = tempfile.TemporaryDirectory()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    zenoh_config = os.path.join(work.name, "zenoh-bridge.json5")
    with open(zenoh_config, "w") as out:
        out.write(
            f'{{ mode: "peer", listen: {{ endpoints: ["{endpoint}"] }}, '
            "scouting: { multicast: { enabled: false }, gossip: { enabled: false } } }\n"
        )
    leg_id = f"py-{os.getpid()}"
    settings = (REPOSITORY / "config" / "dimrad.toml").read_text()
    settings = settings.replace('leg_id = "leg"', f'leg_id = "{leg_id}"').replace(
        'zenoh_config = "config/zenoh-bridge.json5"', f'zenoh_config = "{zenoh_config}"'
    )
    assert leg_id in settings and zenoh_config in settings
    config = os.path.join(work.name, "dimrad.toml")
    with open(config, "w") as out:
        out.write(settings)
    display = open(os.path.join(work.name, "run.jsonl"), "w+")
    log = open(os.path.join(work.name, "run.log"), "w+")
    run = subprocess.Popen(
        [str(dimrad_bin / "dimrad"), "run", "--bridge", "--json", "--config", config,
         "--ipc-prefix", f"t-python-remote-{os.getpid()}"],
        stdout=display, stderr=log, cwd=REPOSITORY,
    )

    def stop():
        run.terminate()
        assert run.wait(timeout=60) == 0, open(log.name).read()
        display.seek(0)
        return [json.loads(line) for line in display]

    yield endpoint, leg_id, stop
    if run.poll() is None:
        run.terminate()
        run.wait(timeout=30)
    work.cleanup()


def connect(endpoint: str, leg_id: str) -> RemoteStairEvents:
    """The remote subscriber, once the run's bridge listens."""
    deadline = time.monotonic() + 30
    while True:
        try:
            return RemoteStairEvents(endpoint=endpoint, leg_id=leg_id)
        except Exception:  # zenoh: nothing listens at the endpoint yet
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)


def test_50_consecutive_remote_events_equal_the_rust_display(running_bridge):
    endpoint, leg_id, stop = running_bridge
    received = []
    with connect(endpoint, leg_id) as events:
        while len(received) < 50:
            event = events.receive(timeout_s=30)
            assert event is not None, f"only {len(received)} events arrived"
            received.append(event)
        assert isinstance(received[0], StairEvent)
        assert events.events_lost == 0
        # Non-blocking: returns at once, an event or None.
        started = time.monotonic()
        events.try_receive()
        assert time.monotonic() - started < 0.05
    shown = {event["frame"]: event for event in stop()}
    frames = [event.frame for event in received]
    assert frames == list(range(frames[0], frames[0] + 50)), frames
    for event in received:
        rust = shown[event.frame]
        assert event.status == rust["status"]
        assert event.gait_phase == rust["gait_phase"]
        assert event.track_status == rust["track_status"]
        assert event.track_frames == rust["track_frames"]
        assert event.t_s == pytest.approx(rust["t_s"], abs=1e-9)
        for name in ("fused", "initial", "enhanced", "staircase"):
            mine, theirs = getattr(event, name), rust[name]
            if theirs is None:
                assert mine is None, (name, event)
            else:
                assert mine == pytest.approx((theirs["depth_cm"], theirs["height_cm"]), abs=1e-3)
        for name in ("gamma_deg", "radar_height_cm", "distance_to_riser_m", "depth_sigma_cm",
                     "height_sigma_cm", "distance_sigma_m"):
            if rust[name] is None:
                assert getattr(event, name) is None, (name, event)
            else:
                assert getattr(event, name) == pytest.approx(rust[name], abs=1e-4)


def test_a_sample_of_another_layout_version_is_refused(running_bridge):
    import zenoh

    endpoint, leg_id, stop = running_bridge
    with connect(endpoint, leg_id) as events:
        assert events.receive(timeout_s=30) is not None
        # What a bridge of another version would put on the key.
        config = zenoh.Config()
        config.insert_json5("mode", '"client"')
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        with zenoh.open(config) as session:
            session.put(
                events.key,
                bytes(232),
                encoding="application/octet-stream;dimrad.StairEvent",
                attachment=b"dimrad.layout-version=99",
            )
            with pytest.raises(LayoutVersionError, match="dimrad.layout-version=99"):
                for _ in range(100):
                    events.receive(timeout_s=5)
    stop()
