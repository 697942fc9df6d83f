"""Stair events of a DimRad leg on another machine, over zenoh.

:class:`RemoteStairEvents` connects as a zenoh client to the leg's bridge
(``dimrad-bridge``, ``dimrad run --bridge``) and subscribes to
``dimrad/<leg_id>/stairs/events``. Each sample is checked as the Rust remote
subscriber checks it: its encoding must name the type
(``application/octet-stream;dimrad.StairEvent``), its attachment and its
header this package's layout version. It needs the ``remote`` extra
(``pip install ./shared/dimrad-python[remote]``, which brings ``eclipse-zenoh``).
"""

import collections
import ctypes
import json
import threading
import time
from typing import Optional

from .events import EventStream, LayoutVersionError, StairEvent
from .layout import LAYOUT_VERSION, LAYOUT_VERSION_KEY, RawStairEvent

#: The encoding of a stair event's own bytes.
RAW_ENCODING = f"application/octet-stream;{RawStairEvent.type_name()}"

#: Events queued before the oldest is dropped (as the Rust subscriber).
QUEUE_CAPACITY = 16


class RemoteStairEvents(EventStream):
    """The stair events of the leg ``leg_id`` whose bridge listens at
    ``endpoint`` (a zenoh endpoint, e.g. ``tcp/192.168.7.2:7447``).

    ``config_file`` is a zenoh configuration file to use instead (e.g. a TLS
    client's with user and password); ``endpoint`` is then optional. A
    reader that falls behind loses the oldest events (:attr:`events_lost`).
    """

    def __init__(
        self,
        endpoint: Optional[str] = None,
        leg_id: str = "leg",
        config_file: Optional[str] = None,
    ):
        import zenoh  # the "remote" extra

        if not leg_id or any(c in leg_id for c in "/*$?#"):
            raise ValueError(f"{leg_id!r} is no leg id: it must be one chunk of a zenoh key")
        if config_file is not None:
            config = zenoh.Config.from_file(config_file)
        else:
            config = zenoh.Config()
            config.insert_json5("mode", '"client"')
            config.insert_json5("scouting/multicast/enabled", "false")
        if endpoint is not None:
            config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        elif config_file is None:
            raise ValueError("give the bridge's endpoint or a zenoh configuration file")
        self.key = f"dimrad/{leg_id}/stairs/events"
        self._queue = collections.deque(maxlen=QUEUE_CAPACITY)
        self._arrived = threading.Condition()
        self._next_sequence = None
        self._lost = 0
        self._session = zenoh.open(config)
        self._subscriber = self._session.declare_subscriber(self.key, self._on_sample)

    def _on_sample(self, sample) -> None:
        # zenoh's thread: keep the newest QUEUE_CAPACITY samples.
        encoding = str(sample.encoding)
        attachment = None if sample.attachment is None else sample.attachment.to_bytes()
        item = (encoding, attachment, sample.payload.to_bytes())
        with self._arrived:
            self._queue.append(item)
            self._arrived.notify()

    def _decode(self, item) -> StairEvent:
        encoding, attachment, payload = item
        if encoding != RAW_ENCODING:
            raise LayoutVersionError(
                f"a sample with encoding {encoding} arrived on {self.key}, expected {RAW_ENCODING}"
            )
        expected = f"{LAYOUT_VERSION_KEY}={LAYOUT_VERSION}".encode()
        if attachment != expected:
            found = "none" if attachment is None else attachment.decode(errors="replace")
            raise LayoutVersionError(
                f"a sample of layout version {found} arrived on {self.key}, this package "
                f"reads {expected.decode()}"
            )
        size = ctypes.sizeof(RawStairEvent)
        if len(payload) != size:
            raise LayoutVersionError(
                f"{len(payload)} bytes arrived on {self.key}, a stair event of this package "
                f"has {size}"
            )
        raw = RawStairEvent.from_buffer_copy(payload)
        if raw.header.layout_version != LAYOUT_VERSION:
            raise LayoutVersionError(
                f"an event of layout version {raw.header.layout_version} arrived, "
                f"this package reads version {LAYOUT_VERSION}"
            )
        sequence = raw.header.sequence
        if self._next_sequence is not None and sequence > self._next_sequence:
            self._lost += sequence - self._next_sequence
        self._next_sequence = sequence + 1
        return StairEvent.from_raw(raw)

    @property
    def events_lost(self) -> int:
        """Events this subscriber never saw (sequence gaps)."""
        return self._lost

    def try_receive(self) -> Optional[StairEvent]:
        """The oldest event not yet taken, or ``None`` at once if there is none."""
        with self._arrived:
            item = self._queue.popleft() if self._queue else None
        return None if item is None else self._decode(item)

    def receive(self, timeout_s: Optional[float] = None) -> Optional[StairEvent]:
        """The next event, waiting for it at most ``timeout_s`` (for ever when
        ``None``); ``None`` if none came in time."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._arrived:
            while not self._queue:
                left_s = None if deadline is None else deadline - time.monotonic()
                if left_s is not None and left_s <= 0:
                    return None
                self._arrived.wait(left_s)
            item = self._queue.popleft()
        return self._decode(item)

    def close(self) -> None:
        """Undeclares the subscriber and closes the session."""
        if hasattr(self, "_subscriber"):
            self._subscriber.undeclare()
            del self._subscriber
        if hasattr(self, "_session"):
            self._session.close()
            del self._session


__all__ = ["RAW_ENCODING", "RemoteStairEvents"]
