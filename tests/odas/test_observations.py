"""One observation type per stream: the same ``SslObs`` / ``SstObs`` from a live event and from a capture
array, with the parser's ``accepted`` flag (the acceptance rule lives in crates/odas only)."""

from __future__ import annotations

import numpy as np
import pytest
from acousticdiffusion import _core
from acousticdiffusion.odas import OdasConfig, SslObs, SstObs, default_captures_dir, parse_stream, read_capture
from acousticdiffusion.odas.live import to_event
from runtime_helpers import assert_same_obs

CAPTURES = default_captures_dir()
needs_captures = pytest.mark.skipif(not CAPTURES.is_dir(), reason="ODAS captures not found")


@needs_captures
@pytest.mark.parametrize("kind", ["ssl", "sst"])
def test_a_live_event_and_a_capture_row_give_the_same_observation(kind: str) -> None:
    folder = CAPTURES / "caller_vs_speaker"
    cfg = OdasConfig()
    arrays = getattr(read_capture(folder, cfg), kind)
    parser = _core.OdasStreamParser(kind, config=cfg.core_dict())
    events = [to_event(d) for d in parser.feed((folder / f"{kind}.json").read_bytes()) + parser.finish()]
    live = [e for e in events if isinstance(e, (SslObs, SstObs))]
    assert len(live) == len(arrays) > 1000
    for i in range(0, len(arrays), 37):
        assert_same_obs(live[i], arrays.obs(i))
    whole = parse_stream((folder / f"{kind}.json").read_bytes(), kind, cfg)
    assert whole.errors == [] and np.array_equal(whole.messages.accepted, arrays.accepted)


@needs_captures
def test_accepted_is_the_parsers_flag_active_and_not_near_vertical() -> None:
    cap = read_capture(CAPTURES / "caller_vs_speaker")
    for a in (cap.ssl, cap.sst):
        assert a is not None and a.accepted.dtype == np.bool_
        assert np.array_equal(a.accepted, ~(a.inactive | a.near_vertical))  # the rule, checked once here
        assert a.accepted.any() and not a.accepted.all()
    assert not cap.sst.accepted[cap.sst.id == 0].any()  # an empty slot is never evidence


def test_thresholds_reach_the_flag() -> None:
    msg = b'{"timeStamp": 3, "src": [{"id": 5, "tag": "dynamic", "x": 1.0, "y": 0.0, "z": 0.1, "activity": 0.6}]}'
    low = parse_stream(msg, "sst", OdasConfig(min_activity=0.5)).messages
    high = parse_stream(msg, "sst", OdasConfig(min_activity=0.7)).messages
    assert low.obs(0).accepted.tolist() == [True] and high.obs(0).accepted.tolist() == [False]
    assert low.obs(0).ids.tolist() == [5] and low.obs(0).timestamp == 3
