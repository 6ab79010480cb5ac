"""The occupancy grid on the wire (the non-ROS path): JSON lines and a compact binary message.

JSON line (one grid per line, UTF-8)::

    {"type": "occupancy", "t": 12.5, "frame": "odom", "resolution": 0.1, "width": 80, "height": 80,
     "origin": [x, y, yaw], "data": [-1, 0, 100, ...]}

``t`` is optional (the runtime stamps a grid on arrival, as it does odometry). ``data`` is row-major (ROS order, ``width x height`` values in -1..100); ``data_b64`` (base64 of the
same values as int8 bytes) may replace it. Binary message (little-endian; 36-byte header, then
``width x height`` int8 cells, row-major)::

    offset  0  4s   magic b"ADOG"
            4  u8   version (1)
            5  u8   frame (0 odom, 1 base_link)
            6  u16  reserved (0)
            8  f64  t (s, the runtime's time base)
           16  f32  resolution (m)
           20  u16  width
           22  u16  height
           24  f32  origin x, f32 origin y, f32 origin yaw

A UDP datagram holds one binary message or one or more JSON lines; a TCP stream may mix both (a
binary message starts with the magic, a JSON line with ``{``). Nothing is ever unpickled or
evaluated: JSON goes through ``json.loads`` with a depth check, the binary header through ``struct``.
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
from typing import Any

import numpy as np

from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy.grid import FRAMES, MAX_SIDE, OccupancyGrid

MAGIC = b"ADOG"
VERSION = 1
HEADER = struct.Struct("<4sBBHdfHHfff")
assert HEADER.size == 36


def encode_binary(grid: OccupancyGrid) -> bytes:
    ox, oy, oyaw = grid.origin
    head = HEADER.pack(MAGIC, VERSION, FRAMES.index(grid.frame), 0, float(grid.stamp), float(grid.resolution),
                       grid.width, grid.height, ox, oy, oyaw)
    return head + np.ascontiguousarray(grid.data, dtype=np.int8).tobytes()


def encode_json(grid: OccupancyGrid, b64: bool = False) -> str:
    d: dict[str, Any] = {"type": "occupancy", "t": grid.stamp, "frame": grid.frame, "resolution": grid.resolution,
                         "width": grid.width, "height": grid.height, "origin": list(grid.origin)}
    if b64:
        d["data_b64"] = base64.b64encode(grid.data.astype(np.int8).tobytes()).decode("ascii")
    else:
        d["data"] = grid.data.reshape(-1).astype(int).tolist()
    return json.dumps(d)


def binary_size(head: bytes) -> int:
    """Total size of the binary message whose header is ``head`` (at least 36 bytes)."""
    magic, version, _f, _r, _t, _res, w, h, *_o = HEADER.unpack_from(head)
    if magic != MAGIC:
        raise OccupancyError(f"binary grid: magic {magic!r} is not {MAGIC!r}")
    if version != VERSION:
        raise OccupancyError(f"binary grid: version {version} is not {VERSION}")
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise OccupancyError(f"binary grid: size {w} x {h} must be 1..{MAX_SIDE} cells per side")
    return HEADER.size + w * h


def decode_binary(msg: bytes) -> OccupancyGrid:
    if len(msg) < HEADER.size:
        raise OccupancyError(f"binary grid: {len(msg)} bytes is shorter than the {HEADER.size}-byte header")
    n = binary_size(msg)
    if len(msg) != n:
        raise OccupancyError(f"binary grid: {len(msg)} bytes, the header says {n}")
    _m, _v, frame, _r, t, res, w, h, ox, oy, oyaw = HEADER.unpack_from(msg)
    if frame >= len(FRAMES):
        raise OccupancyError(f"binary grid: frame code {frame} is not 0 (odom) or 1 (base_link)")
    data = np.frombuffer(msg, dtype=np.int8, offset=HEADER.size).reshape(h, w).copy()
    return OccupancyGrid(t, FRAMES[frame], res, (ox, oy, oyaw), data)


def _depth(v: Any, limit: int = 4) -> int:
    if limit < 0:
        return 99
    if isinstance(v, dict):
        return 1 + max((_depth(x, limit - 1) for x in v.values()), default=0)
    if isinstance(v, list):
        return 1 + max((_depth(x, limit - 1) for x in v[:1] + v[-1:]), default=0) if not all(
            isinstance(x, (int, float)) for x in v) else 1
    return 0


def _int(d: dict[str, Any], key: str) -> int:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise OccupancyError(f"JSON grid: `{key}` = {v!r} must be an integer")
    return v


def decode_json(line: str | bytes) -> OccupancyGrid:
    try:
        d = json.loads(line)
    except (ValueError, UnicodeDecodeError) as exc:
        raise OccupancyError(f"JSON grid: not JSON ({exc})") from None
    if not isinstance(d, dict):
        raise OccupancyError(f"JSON grid: a line must be an object, got {type(d).__name__}")
    if _depth(d) > 2:
        raise OccupancyError("JSON grid: nested too deeply")
    if d.get("type", "occupancy") != "occupancy":
        raise OccupancyError(f"JSON grid: `type` = {d.get('type')!r} must be 'occupancy'")
    w, h = _int(d, "width"), _int(d, "height")
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise OccupancyError(f"JSON grid: size {w} x {h} must be 1..{MAX_SIDE} cells per side")
    origin = d.get("origin")
    if not isinstance(origin, list) or len(origin) != 3:
        raise OccupancyError(f"JSON grid: `origin` = {origin!r} must be [x, y, yaw]")
    if "data_b64" in d:
        raw = d["data_b64"]
        if not isinstance(raw, str):
            raise OccupancyError("JSON grid: `data_b64` must be a base64 string")
        try:
            cells = np.frombuffer(base64.b64decode(raw, validate=True), dtype=np.int8)
        except (binascii.Error, ValueError) as exc:
            raise OccupancyError(f"JSON grid: `data_b64` is not base64 ({exc})") from None
    else:
        vals = d.get("data")
        if not isinstance(vals, list):
            raise OccupancyError(f"JSON grid: `data` must be a list of integers, got {type(vals).__name__}")
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            raise OccupancyError("JSON grid: `data` must hold integers only")
        arr = np.asarray(vals, dtype=np.int64)
        if arr.size and (arr.min() < -1 or arr.max() > 100):
            bad = int(arr[(arr < -1) | (arr > 100)][0])
            raise OccupancyError(f"JSON grid: `data` value {bad} is outside -1..100")
        cells = arr.astype(np.int8)
    if cells.size != w * h:
        raise OccupancyError(f"JSON grid: {cells.size} cells, width x height = {w * h}")
    frame = d.get("frame")
    if not isinstance(frame, str):
        raise OccupancyError(f"JSON grid: `frame` = {frame!r} must be a string")
    return OccupancyGrid(d.get("t", 0.0), frame, d.get("resolution"), tuple(origin), cells.reshape(h, w).copy())  # type: ignore[arg-type]


def decode_datagram(data: bytes) -> list[OccupancyGrid | OccupancyError]:
    """One UDP datagram: a binary message, or JSON lines (each decoded alone: a bad line does not spoil
    the others). Errors are returned in place, not raised."""
    if data.startswith(MAGIC):
        try:
            return [decode_binary(data)]
        except OccupancyError as exc:
            return [exc]
    out: list[OccupancyGrid | OccupancyError] = []
    for line in data.split(b"\n"):
        if line.strip():
            try:
                out.append(decode_json(line))
            except OccupancyError as exc:
                out.append(exc)
    return out


class StreamDecoder:
    """A TCP byte stream of binary messages and JSON lines, any chunking. A JSON line longer than
    ``max_line_bytes`` is dropped as it arrives (never buffered whole); after junk the decoder skips to
    the next newline."""

    def __init__(self, max_line_bytes: int = 1 << 22) -> None:
        self.max_line_bytes = max_line_bytes
        self._buf = bytearray()
        self._skipping = False

    def feed(self, data: bytes) -> list[OccupancyGrid | OccupancyError]:
        self._buf += data
        out: list[OccupancyGrid | OccupancyError] = []
        while self._buf:
            if self._skipping:
                nl = self._buf.find(b"\n")
                if nl < 0:
                    self._buf.clear()
                    break
                del self._buf[:nl + 1]
                self._skipping = False
                continue
            if self._buf[:1] in (b"\n", b"\r", b" "):
                del self._buf[:1]
                continue
            if self._buf[:4] == MAGIC[:len(self._buf[:4])] and len(self._buf) < HEADER.size:
                break  # wait for the header
            if self._buf.startswith(MAGIC):
                try:
                    n = binary_size(bytes(self._buf[:HEADER.size]))
                except OccupancyError as exc:
                    out.append(exc)
                    self._skipping = True
                    continue
                if len(self._buf) < n:
                    break
                msg = bytes(self._buf[:n])
                del self._buf[:n]
                try:
                    out.append(decode_binary(msg))
                except OccupancyError as exc:
                    out.append(exc)
                continue
            nl = self._buf.find(b"\n")
            if nl < 0:
                if len(self._buf) > self.max_line_bytes:
                    out.append(OccupancyError(f"JSON grid: line longer than {self.max_line_bytes} bytes, dropped"))
                    self._buf.clear()
                    self._skipping = True
                break
            line = bytes(self._buf[:nl])
            del self._buf[:nl + 1]
            if len(line) > self.max_line_bytes:
                out.append(OccupancyError(f"JSON grid: line longer than {self.max_line_bytes} bytes, dropped"))
                continue
            try:
                out.append(decode_json(line))
            except OccupancyError as exc:
                out.append(exc)
        return out
