"""DimRad for Python: the stair events of a running DimRad system.

>>> from dimrad import StairEvents
>>> events = StairEvents(prefix="dimrad", iceoryx2_config="config/iceoryx2.toml")  # doctest: +SKIP
>>> for event in events:                                                           # doctest: +SKIP
...     print(event.frame, event.status, event.fused, event.height_sigma_cm)

:class:`StairEvents` reads them over iceoryx2 shared memory on the machine
that runs the system; :class:`RemoteStairEvents` from another machine over
zenoh, through the leg's bridge (the ``remote`` extra:
``pip install ./shared/dimrad-python[remote]``):

>>> from dimrad import RemoteStairEvents
>>> for event in RemoteStairEvents(endpoint="tcp/192.168.7.2:7447", leg_id="leg"):  # doctest: +SKIP
...     print(event.frame, event.status, event.fused)

 :mod:`dimrad.layout` is the ctypes mirror of the
Rust type, checked against ``dimrad layout`` by the package's tests.
"""

from .events import Dimensions, LayoutVersionError, StairEvent, StairEvents
from .layout import LAYOUT_VERSION
from .remote import RemoteStairEvents

__all__ = [
    "Dimensions",
    "LAYOUT_VERSION",
    "LayoutVersionError",
    "RemoteStairEvents",
    "StairEvent",
    "StairEvents",
]
