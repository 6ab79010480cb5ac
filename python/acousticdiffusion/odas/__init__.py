"""The ODAS link: capture reading, the live listener ODAS connects to, and an ODAS emulator.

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
    SslEvent,
    SstEvent,
    StreamStatus,
)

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
    "SslEvent",
    "SstArrays",
    "SstEvent",
    "StreamStatus",
    "default_captures_dir",
    "read_capture",
    "resolve_capture",
]
