"""Shoal external nodes in Python (docs/protocol.md), on PyPI iceoryx2==0.10.0.

Write a class with ``kind`` (CONTROLLER or FULL), an optional ``welcome(w)`` and
``step(tick) -> Reply``, then call ``serve(node)``. Shoal starts the script with the run's
iceoryx2 prefix and root in the environment (SHOAL_IOX2_PREFIX, SHOAL_IOX2_ROOT,
SHOAL_NODE_INDEX), or prints them for ``attach``.

The frames are fixed little-endian layouts (``struct`` formats below); ``protocol`` holds the
pure encoding, this module the iceoryx2 link.
"""

from .protocol import (  # noqa: F401
    CONTROLLER,
    FULL,
    PROTOCOL_VERSION,
    Inbound,
    Measurement,
    Message,
    ProtocolError,
    Reply,
    Tick,
    Welcome,
    airtime_bytes,
)
from .link import serve, serve_at  # noqa: F401
