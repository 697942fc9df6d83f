"""StairEvents receives the running system's events, equal to its display."""

import json
import os
import subprocess
import tempfile

import pytest

from dimrad import StairEvent, StairEvents


@pytest.fixture()
def running_replay(dimrad_bin):
    """A replay of a simulated recording through the running system: its
    prefix, and a function that waits for its end and returns its events."""
    work = tempfile.TemporaryDirectory()
    recording = os.path.join(work.name, "rec")
    subprocess.run(
        [str(dimrad_bin / "dimrad"), "sim", "recording", "--out", recording,
         "--frames", "40", "--seed", "3"],
        check=True, capture_output=True,
    )
    prefix = f"t-python-{os.getpid()}"
    display = open(os.path.join(work.name, "run.jsonl"), "w+")
    log = open(os.path.join(work.name, "run.log"), "w+")
    run = subprocess.Popen(
        [str(dimrad_bin / "dimrad"), "run", "--source", "replay", "--recording", recording,
         "--ipc-prefix", prefix, "--json"],
        stdout=display, stderr=log,
    )

    def finish():
        assert run.wait(timeout=120) == 0, open(log.name).read()
        display.seek(0)
        return [json.loads(line) for line in display]

    yield prefix, finish
    if run.poll() is None:
        run.terminate()
        run.wait(timeout=30)
    work.cleanup()


def test_consecutive_events_equal_the_rust_display(running_replay, iceoryx2_config):
    prefix, finish = running_replay
    with StairEvents(prefix=prefix, iceoryx2_config=iceoryx2_config, wait_s=60) as events:
        received = []
        while len(received) < 20:
            event = events.receive(timeout_s=60)
            assert event is not None, f"only {len(received)} events arrived"
            received.append(event)
        assert isinstance(received[0], StairEvent)
    shown = {event["frame"]: event for event in finish()}
    frames = [event.frame for event in received]
    assert frames == list(range(frames[0], frames[0] + 20)), frames
    for event in received:
        rust = shown[event.frame]
        assert event.status == rust["status"]
        assert event.track_status == rust["track_status"]
        # f32 values: exact here, in their shortest decimal form in JSON.
        for name in ("fused", "initial", "staircase"):
            mine, theirs = getattr(event, name), rust[name]
            if theirs is None:
                assert mine is None, (name, event)
            else:
                assert mine == pytest.approx((theirs["depth_cm"], theirs["height_cm"]), abs=1e-3)
        for name in ("height_sigma_cm", "distance_to_riser_m"):
            if rust[name] is None:
                assert getattr(event, name) is None, (name, event)
            else:
                assert getattr(event, name) == pytest.approx(rust[name], abs=1e-5)


def test_no_system_is_a_clear_error_after_the_wait(iceoryx2_config):
    with pytest.raises(Exception):
        StairEvents(prefix=f"t-python-none-{os.getpid()}", iceoryx2_config=iceoryx2_config,
                    wait_s=0.2)
