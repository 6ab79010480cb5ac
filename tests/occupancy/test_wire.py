"""The grid on the wire: binary and JSON round trips, every malformed message a named error, any chunking."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from acousticdiffusion.errors import OccupancyError
from acousticdiffusion.occupancy import wire
from acousticdiffusion.occupancy.grid import OccupancyGrid
from hypothesis import given, settings
from hypothesis import strategies as st


def sample(seed: int = 0, w: int = 7, h: int = 5, frame: str = "odom") -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    return OccupancyGrid(float(rng.uniform(0, 100)), frame, 0.05, (1.5, -2.0, 0.25),
                         rng.integers(-1, 101, (h, w)).astype(np.int8))


def same(a: OccupancyGrid, b: OccupancyGrid, exact: bool = True) -> bool:
    tol = 0 if exact else 1e-6
    return (a.frame == b.frame and abs(a.stamp - b.stamp) <= tol and abs(a.resolution - b.resolution) <= tol
            and np.allclose(a.origin, b.origin, atol=tol) and np.array_equal(a.data, b.data))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 1000), st.integers(1, 40), st.integers(1, 40), st.sampled_from(["odom", "base_link"]))
def test_binary_and_json_round_trip(seed: int, w: int, h: int, frame: str) -> None:
    g = sample(seed, w, h, frame)
    b = wire.encode_binary(g)
    assert len(b) == 36 + w * h
    assert same(wire.decode_binary(b), g, exact=False)  # the header's floats are float32
    assert same(wire.decode_json(wire.encode_json(g)), g)
    assert same(wire.decode_json(wire.encode_json(g, b64=True)), g)


def _json(**kw: object) -> str:
    d = json.loads(wire.encode_json(sample()))
    d.update(kw)
    return json.dumps({k: v for k, v in d.items() if v is not None})


@pytest.mark.parametrize("line, match", [
    ("not json", "not JSON"),
    ("[1, 2]", "object"),
    (_json(type="odometry"), "type"),
    (_json(width=3), "cells"),
    (_json(width="7"), "width"),
    (_json(height=True), "height"),
    (_json(origin=[0, 0]), "origin"),
    (_json(frame="map"), "frame"),
    (_json(resolution=-1), "resolution"),
    (_json(t="now"), "stamp"),
    (_json(data=[0] * 34 + [200]), "200"),
    (_json(data=[0.5] * 35), "integers"),
    (_json(data=None, data_b64="!!"), "base64"),
    (json.dumps({"a": {"b": {"c": {"d": 1}}}}), "deeply"),
])
def test_a_malformed_json_grid_names_what_is_wrong(line: str, match: str) -> None:
    with pytest.raises(OccupancyError, match=match):
        wire.decode_json(line)


def test_a_malformed_binary_grid_names_what_is_wrong() -> None:
    b = wire.encode_binary(sample())
    with pytest.raises(OccupancyError, match="shorter"):
        wire.decode_binary(b[:20])
    with pytest.raises(OccupancyError, match="header says"):
        wire.decode_binary(b[:-1])
    with pytest.raises(OccupancyError, match="magic"):
        wire.decode_binary(b"XXXX" + b[4:])
    with pytest.raises(OccupancyError, match="version"):
        wire.decode_binary(b[:4] + b"\x07" + b[5:])
    with pytest.raises(OccupancyError, match="frame code"):
        wire.decode_binary(b[:5] + b"\x05" + b[6:])
    bad = bytearray(b)
    bad[36] = 0x7F  # a cell value of 127
    with pytest.raises(OccupancyError, match="127"):
        wire.decode_binary(bytes(bad))


def test_a_pickle_is_never_unpickled() -> None:
    payload = pickle.dumps(sample())
    out = wire.decode_datagram(payload)
    assert out and all(isinstance(x, OccupancyError) for x in out)
    src = "".join(open(m.__file__).read() for m in (wire,))  # type: ignore[arg-type]
    assert "import pickle" not in src and "eval(" not in src


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 400), max_size=6))
def test_a_tcp_stream_of_mixed_messages_decodes_the_same_in_any_chunking(cuts: list[int]) -> None:
    a, b = sample(1), sample(2, frame="base_link")
    stream = wire.encode_binary(a) + (wire.encode_json(b) + "\n").encode() + b"junk {\n" + wire.encode_binary(b)
    dec = wire.StreamDecoder()
    out = []
    pos = 0
    for c in sorted(set(min(c, len(stream)) for c in cuts)) + [len(stream)]:
        out += dec.feed(stream[pos:c])
        pos = c
    kinds = [type(x).__name__ for x in out]
    assert kinds == ["OccupancyGrid", "OccupancyGrid", "OccupancyError", "OccupancyGrid"]
    assert same(out[1], b) and same(out[0], a, exact=False) and same(out[3], b, exact=False)


def test_an_overlong_line_is_dropped_without_buffering_it() -> None:
    dec = wire.StreamDecoder(max_line_bytes=100)
    out = dec.feed(b"{" + b" " * 200)
    assert len(out) == 1 and "longer" in str(out[0]) and len(dec._buf) == 0
    out = dec.feed(b" still the long line\n" + wire.encode_binary(sample()))
    assert [type(x).__name__ for x in out] == ["OccupancyGrid"]


def test_a_datagram_may_hold_several_json_lines_and_a_bad_one_spoils_none() -> None:
    lines = (wire.encode_json(sample(1)) + "\nnope\n" + wire.encode_json(sample(2)) + "\n").encode()
    assert [type(x).__name__ for x in wire.decode_datagram(lines)] == ["OccupancyGrid", "OccupancyError", "OccupancyGrid"]
