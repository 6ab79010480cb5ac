"""The ODAS link (pure I/O): capture reading, the live listener ODAS connects to, an ODAS emulator, and
the one observation type per JSON stream (``SslObs``, ``SstObs``).

The parsing, demux and sockets are compiled Rust (``acousticdiffusion._core``); see docs/odas.md.
"""

from __future__ import annotations

from acousticdiffusion.odas.captures import (
    Capture,
    CaptureError,
    SeparatedAudio,
    SslArrays,
    SstArrays,
    default_captures_dir,
    parse_stream,
    read_capture,
    resolve_capture,
)
from acousticdiffusion.odas.link_config import ARRAY_FRAME, ListenerSettings, OdasConfig
from acousticdiffusion.odas.live import (
    AudioEvent,
    ConnectionEvent,
    ErrorEvent,
    HandoverEvent,
    LinkEvent,
    OdasLink,
    StreamStatus,
)
from acousticdiffusion.odas.observations import SslObs, SstObs

__all__ = [
    "ARRAY_FRAME",
    "AudioEvent",
    "Capture",
    "CaptureError",
    "ConnectionEvent",
    "ErrorEvent",
    "HandoverEvent",
    "LinkEvent",
    "ListenerSettings",
    "OdasConfig",
    "OdasLink",
    "SeparatedAudio",
    "SslArrays",
    "SslObs",
    "SstArrays",
    "SstObs",
    "StreamStatus",
    "default_captures_dir",
    "parse_stream",
    "read_capture",
    "resolve_capture",
]
