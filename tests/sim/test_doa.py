"""The DoA simulator: ODAS's wire format, the ODAS parser, and the published fit to the real captures."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from acousticdiffusion import _core
from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.odas.link_config import ARRAY_FRAME
from acousticdiffusion.sim import fit
from acousticdiffusion.sim.doa import PHANTOM, SimSource, simulate
from acousticdiffusion.sim.odas_format import separated_hops, ssl_message, ssl_messages, sst_message, sst_messages
from acousticdiffusion.sim.params import SimParams
from acousticdiffusion.sim.stats import stream_stats, truth_from_json

REPO = Path(__file__).resolve().parents[2]
FIT_JSON = REPO / "docs" / "simulator_fit.json"
CAPTURES = default_captures_dir()
needs_captures = pytest.mark.skipif(not (CAPTURES / "caller_only" / "sst.json").is_file(),
                                    reason=f"real ODAS captures not found at {CAPTURES} (set AD_ODAS_CAPTURES)")


def _one_source(n: int = 1500, az_deg: float = 60.0, audio: bool = False) -> SimSource:
    act = np.zeros(n, dtype=bool)
    act[100:500] = True
    act[700:1100] = True
    sig = (0.1 * np.sin(np.arange(n * 128) * 0.05)).astype(np.float32) if audio else None
    return SimSource(np.full(n, math.radians(az_deg)), np.full(n, math.radians(12.0)), act, 1.0, 1.0, sig)


def test_stream_is_odas_format_and_parses_whole_and_chunked() -> None:
    st = simulate([_one_source()], SimParams(), np.random.default_rng(3), first_timestamp=5000)
    ssl, sst = b"".join(ssl_messages(st)), b"".join(sst_messages(st))
    # the layout of ODAS's own pretty-printer (capture README): 4-space indent, one entry per line, %.3f
    empty = '        { "id": 0, "tag": "", "x": 0.000, "y": 0.000, "z": 0.000, "activity": 0.000 }'
    assert sst.startswith(('{\n    "timeStamp": 5000,\n    "src": [\n' + ",\n".join([empty] * 4) + "\n    ]\n}\n").encode())
    entry = rb'        \{ "id": [1-9]\d*, "tag": "dynamic", "x": -?\d\.\d{3}, "y": -?\d\.\d{3}, "z": -?\d\.\d{3}, "activity": [01]\.\d{3} \}'
    assert re.search(rb'\{\n    "timeStamp": \d+,\n    "src": \[\n' + entry + rb',\n', sst)
    assert re.match(rb'\{\n    "timeStamp": 5000,\n    "src": \[\n        \{ "x": 0\.000, "y": 0\.000, "z": 1\.000, "E": 0\.000 \},\n', ssl)
    real = CAPTURES / "caller_only"
    if real.is_dir():  # byte-identical to ODAS's first messages (dummy SSL, empty SST)
        assert ssl_message(1, st.ssl[0]).encode() == (real / "ssl.json").read_bytes().split(b"}\n{")[0] + b"}\n"
        z = np.zeros(4, dtype=np.int64)
        assert sst_message(1, z, np.zeros((4, 3)), np.zeros(4)).encode() == (real / "sst.json").read_bytes().split(b"}\n{")[0] + b"}\n"
    for kind, data in (("ssl", ssl), ("sst", sst)):
        whole = _core.parse_odas(data, kind, config=ARRAY_FRAME.core_dict())
        assert whole["errors"] == []
        assert len(whole["messages"]["timestamp"]) == 1500
        parser = _core.OdasStreamParser(kind, config=ARRAY_FRAME.core_dict())
        rng = np.random.default_rng(0)
        events, i = [], 0
        while i < len(data):
            c = int(rng.integers(1, 700))
            events += parser.feed(data[i : i + c])
            i += c
        events += parser.finish()
        assert [e["type"] for e in events] == [kind] * 1500
        assert [e["timestamp"] for e in events] == list(range(5000, 6500))
    got = _core.parse_odas(sst, "sst", config=ARRAY_FRAME.core_dict())["messages"]
    live = got["id"] != 0
    # tracks sit near the true azimuth (array frame)
    assert np.all(np.abs(np.degrees(got["azimuth"][live]) - 60.0) < 15.0)


def test_track_life_cycle_ids_slots_and_linger() -> None:
    p = dataclasses.replace(SimParams(), dropout_rate_per_s=0.0, duplicate_prob=0.0, phantom_rate_per_s=0.0)
    st = simulate([_one_source()], p, np.random.default_rng(1))
    ids = [int(i) for i in np.unique(st.sst_id) if i]
    assert len(ids) == 2  # the 1.6 s pause outlives the 1.2 s inactivity limit: a new track, a new id
    assert ids[1] > ids[0]
    for tid, (_on, off) in zip(ids, ((100, 500), (700, 1100))):
        rows = np.nonzero((st.sst_id == tid).any(axis=1))[0]
        linger_s = (rows[-1] - off) * p.hop_s
        assert 1.0 < linger_s < 1.35, linger_s  # 1.2 s limit with one live track
        assert 0 < (rows[0] - _on) * p.hop_s < 0.5  # born after probation
        assert len(set(np.nonzero(st.sst_id == tid)[1])) == 1  # keeps its slot


def test_phantoms_are_near_vertical_and_flagged_by_the_parser() -> None:
    p = dataclasses.replace(SimParams(), phantom_rate_per_s=3.0)
    st = simulate([_one_source()], p, np.random.default_rng(2))
    phantoms = [t for t, s in st.track_source.items() if s == PHANTOM]
    assert phantoms
    got = _core.parse_odas(b"".join(sst_messages(st)), "sst", config=ARRAY_FRAME.core_dict())["messages"]
    for tid in phantoms:
        assert got["near_vertical"][got["id"] == tid].all()


def test_rotation_lags_tracks() -> None:
    """DESIGN.md section 4: tracks lag the robot's own rotation (2-4 deg standing, 8-18 deg turning)."""
    n = 1500
    hop = SimParams().hop_s
    act = (np.arange(n) * hop % 2.0) < 1.4  # speech with pauses
    act[:60] = False
    sign = np.where((np.arange(n) * hop // 2.5) % 2 == 0, 1.0, -1.0)  # the robot turns back and forth
    az = np.cumsum(sign * math.radians(30.0) * hop)
    turning = SimSource((az + np.pi) % (2 * np.pi) - np.pi, np.full(n, 0.2), act)
    still = SimSource(np.zeros(n), np.full(n, 0.2), act)
    errs = []
    for src in (still, turning):
        e = []
        for seed in range(3):
            st = simulate([src], SimParams(), np.random.default_rng(seed))
            k = (st.sst_id != 0) & (st.sst_activity > 0.5)
            taz = np.arctan2(st.sst_xyz[..., 1], st.sst_xyz[..., 0])
            d = np.degrees(np.remainder(taz - src.az[:, None] + np.pi, 2 * np.pi) - np.pi)
            e.append(np.abs(d[k]))
        errs.append(float(np.median(np.concatenate(e))))
    assert errs[0] < 4.0 and errs[1] > errs[0] + 3.0 and errs[1] < 25.0, errs


def test_separated_audio_follows_slots() -> None:
    st = simulate([_one_source(audio=True)], SimParams(), np.random.default_rng(4))
    hops = separated_hops(st)
    assert len(hops) == 1500 and all(len(h) == 4 * 128 * 2 for h in hops)
    pcm = np.frombuffer(b"".join(hops), "<i2").reshape(1500, 128, 4)
    occupied = st.sst_id != 0
    for h in range(1, 1500):
        for k in range(4):
            if not occupied[h, k] and not occupied[h - 1, k]:
                assert not pcm[h, :, k].any()
    h, k = np.argwhere(occupied)[10]
    assert np.abs(pcm[h, :, k].astype(int) - 10).max() > 100  # the source's audio, on a +10 LSB offset


@needs_captures
def test_statistics_within_the_published_fit() -> None:
    published = json.loads(FIT_JSON.read_text())
    # the code's defaults are the published fit
    assert {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(SimParams()).items()} == published["params"]
    assert all(row["within"] for row in published["statistics"].values()), "the published fit has a statistic outside tolerance"
    real_raw = fit.load_real(CAPTURES)
    sums, _ = fit.simulated_summaries(real_raw, SimParams(), seeds=8, seed0=777)
    for key, row in published["statistics"].items():
        value = float(np.median([s[key] for s in sums]))  # rare events make single runs heavy-tailed
        assert row["sim_p10"] - 1e-9 <= value <= row["sim_p90"] + 1e-9, (key, value, row)


@needs_captures
def test_real_capture_statistics_match_their_readmes() -> None:
    d = CAPTURES / "caller_only"
    ssl, sst = fit.parse((d / "ssl.json").read_bytes(), (d / "sst.json").read_bytes())
    s = stream_stats(ssl, sst, truth_from_json(d / "truth.json", len(sst["timestamp"])))
    assert s["n_tracks"] == 1 and s["first_id"] == 4  # README: one track, id 4 (1-3 died in probation)
    assert abs(s["linger_s"][0] - 1.16) < 0.05  # ends 10.50 s, last phrase ends 9.34 s
    assert 0.90 < s["ssl_within10"] < 0.93  # README: 91.5 %
