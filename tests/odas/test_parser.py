"""The incremental parser from Python: chunking invariance and malformed input."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import acousticdiffusion._core as core
from acousticdiffusion.odas import default_captures_dir

ROOT = default_captures_dir()
FILES = {(s, k): (ROOT / s / f"{k}.json").read_bytes()
         for s in ["caller_only", "caller_vs_phone", "caller_vs_speaker", "rotating_caller"] for k in ["ssl", "sst"]}


def feed(kind: str, data: bytes, cuts: list[int]) -> list[dict[str, Any]]:
    p = core.OdasStreamParser(kind)
    out: list[dict[str, Any]] = []
    start = 0
    for c in sorted(cuts):
        out += p.feed(data[start:c])
        start = max(start, c)
    out += p.feed(data[start:])
    out += p.finish()
    return out


def key(ev: dict[str, Any]) -> tuple[object, ...]:
    if ev["type"] == "error":
        return ("error", ev["offset"], ev["message"])
    arr = ev["pots"] if ev["type"] == "ssl" else ev["xyz"]
    return (ev["type"], ev["timestamp"], np.asarray(arr).tobytes(), tuple(ev.get("tag", ())))


@settings(max_examples=12, deadline=None)
@given(which=st.sampled_from(sorted(FILES)), cuts=st.lists(st.integers(0, 620_000), max_size=300))
def test_random_rechunking_gives_identical_messages(which: tuple[str, str], cuts: list[int]) -> None:
    data = FILES[which]
    kind = which[1]
    events = feed(kind, data, cuts)
    assert [e["type"] for e in events] == [kind] * 1501
    whole = core.parse_odas(data, kind)["messages"]
    np.testing.assert_array_equal([e["timestamp"] for e in events], whole["timestamp"])
    field = "pots" if kind == "ssl" else "xyz"
    np.testing.assert_array_equal(np.stack([e[field] for e in events]), whole[field])
    assert [key(e) for e in events] == [key(e) for e in feed(kind, data, [])]


def ssl(ts: int) -> bytes:
    return (
        f'{{\n    "timeStamp": {ts},\n    "src": [\n'
        f'        {{ "x": 0.100, "y": -0.000, "z": 0.995, "E": 0.500 }}\n    ]\n}}\n'
    ).encode()


def timestamps(events: list[dict[str, object]]) -> list[object]:
    return [e["timestamp"] for e in events if e["type"] != "error"]


def errors(events: list[dict[str, object]]) -> list[dict[str, object]]:
    return [e for e in events if e["type"] == "error"]


BIG = b'{\n    "timeStamp": 2,\n    "src": [\n' + b'        { "x": 0.1, "y": 0.2, "z": 0.3, "E": 0.4 },\n' * 22000 + b'        { "x": 0.1, "y": 0.2, "z": 0.3, "E": 0.4 }\n    ]\n}\n'

MALFORMED = {
    "truncated object": ssl(2)[:60],
    "garbage between objects": b"\x00\xffnot json}]",
    "one-MiB object": BIG,
    "non-numeric field": ssl(2).replace(b'"y": -0.000', b'"y": "north"'),
    "nan field": ssl(2).replace(b'"E": 0.500', b'"E": nan'),
    "missing src": b'{\n    "timeStamp": 2\n}\n',
}


def test_malformed_input_gives_errors_and_keeps_neighbours() -> None:
    assert len(BIG) > 1 << 20
    for what, bad in MALFORMED.items():
        data = ssl(1) + bad + ssl(3) + ssl(4)
        for cuts in ([], list(range(0, len(data), 4096)), list(range(0, min(len(data), 3000), 7))):
            events = feed("ssl", data, cuts)
            assert timestamps(events) == [1, 3, 4], (what, cuts[:3])
            errs = errors(events)
            assert len(errs) == 1, (what, errs)
            offset = errs[0]["offset"]
            assert isinstance(offset, int) and len(ssl(1)) <= offset <= len(ssl(1)) + len(bad), (what, errs)
            assert f"byte {offset}" in str(errs[0]["message"])
    msg = errors(feed("ssl", ssl(1) + MALFORMED["missing src"], []))[0]["message"]
    assert "missing field `src`" in str(msg)
    msg = errors(feed("ssl", ssl(1) + MALFORMED["non-numeric field"], []))[0]["message"]
    assert "src[0].y" in str(msg) and "expected a number" in str(msg)
    msg = errors(feed("ssl", MALFORMED["one-MiB object"], []))[0]["message"]
    assert "65536-byte cap" in str(msg)


def test_memory_stays_bounded_on_an_endless_object() -> None:
    p = core.OdasStreamParser("ssl", config={"max_message_bytes": 4096})
    events = p.feed(b'{ "timeStamp": 1, "src": [')
    for _ in range(200):
        events += p.feed(b'{"x": 1, "y": 2, "z": 3, "E": 4}, ' * 30)
        assert p.buffered <= 4096 + 1024
    events += p.feed(b"]}\n" + ssl(2))
    assert timestamps(events) == [2]
    assert "4096-byte cap" in str(errors(events)[0]["message"])


def test_tolerates_whitespace_variants_and_unknown_fields() -> None:
    data = FILES[("caller_only", "sst")].decode()
    variant = re.sub(r"\n\s*", "", data).replace('"id"', '"extra": {"a": [1e3, null]}, "id"').encode()
    a = core.parse_odas(variant, "sst")
    b = core.parse_odas(FILES[("caller_only", "sst")], "sst")
    assert a["errors"] == []
    for k in ("timestamp", "id", "xyz", "activity", "tag_code"):
        np.testing.assert_array_equal(a["messages"][k], b["messages"][k])
