"""The four real ODAS captures through the Python API (acousticdiffusion.odas / _core)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import acousticdiffusion._core as core
from acousticdiffusion.angles import wrap
from acousticdiffusion.odas import ARRAY_FRAME, OdasConfig, default_captures_dir, read_capture
from acousticdiffusion.tomlconfig import ConfigError

SCENES = ["caller_only", "caller_vs_phone", "caller_vs_speaker", "rotating_caller"]
ROOT = default_captures_dir()

# (track id, slot, first timeStamp, last timeStamp), from each capture's README table.
TRACKS = {
    "caller_only": [(4, 0, 153, 1312)],
    "caller_vs_phone": [(4, 0, 202, 1444)],
    "caller_vs_speaker": [(6, 0, 90, 1491), (7, 1, 258, 1492), (9, 2, 581, 1491)],
    "rotating_caller": [(1, 0, 78, 1501)],
}


def test_captures_are_there() -> None:
    assert (ROOT / "caller_only" / "sst.json").is_file(), f"ODAS captures not found at {ROOT} (set AD_ODAS_CAPTURES)"


def test_readme_tables_are_what_the_test_expects() -> None:
    # Guard against the table above drifting from the READMEs.
    for scene, rows in TRACKS.items():
        text = (ROOT / scene / "README.md").read_text()
        found = [(int(a), int(b), int(c), int(d)) for a, b, c, d in re.findall(r"^\| (\d+) \| (\d+) \| (\d+)-(\d+) ", text, re.M)]
        assert found == rows, scene


@pytest.mark.parametrize("scene", SCENES)
def test_capture_parses_completely(scene: str) -> None:
    cap = read_capture(ROOT / scene)
    assert cap.errors == []
    assert cap.ssl is not None and cap.sst is not None and cap.audio is not None
    assert len(cap.ssl) == 1501 and len(cap.sst) == 1501
    assert cap.audio.frames == 192128
    assert cap.audio.samples.dtype == np.float32 and cap.audio.samples.shape == (1501, 4, 128)
    np.testing.assert_array_equal(cap.ssl.timestamp, np.arange(1, 1502))
    np.testing.assert_array_equal(cap.sst.timestamp, np.arange(1, 1502))
    np.testing.assert_allclose(cap.sst.t, np.arange(1, 1502) * 128 / 16000)
    assert cap.ssl.pots.shape == (1501, 4, 4)
    # Audio hop h pairs with SST timeStamp h + 1: its track ids are that message's slot ids.
    np.testing.assert_array_equal(cap.audio.track_ids, cap.sst.id)


@pytest.mark.parametrize("scene", SCENES)
def test_sst_tracks_match_readme(scene: str) -> None:
    sst = read_capture(ROOT / scene).sst
    assert sst is not None
    rows = []
    for tid in sst.track_ids():
        hops, slots = np.nonzero(sst.id == tid)
        assert len(set(slots.tolist())) == 1, f"track {tid} changed slot"
        rows.append((tid, int(slots[0]), int(sst.timestamp[hops.min()]), int(sst.timestamp[hops.max()])))
    assert rows == TRACKS[scene]
    occupied = sst.id != 0
    assert sst.tag_names == ["", "dynamic"]
    np.testing.assert_array_equal(sst.tag_code, occupied.astype(np.int64))
    assert sst.tag(int(np.argmax(occupied[:, 0])), 0) == "dynamic" and sst.tag(0, 0) == ""
    assert np.isnan(sst.azimuth[~occupied]).all()


def test_values_equal_pythons_json() -> None:
    """The compiled parser agrees with json.loads on every number of a capture."""
    data = (ROOT / "caller_vs_speaker" / "sst.json").read_text()
    dec = json.JSONDecoder()
    objs, i = [], 0
    while i < len(data):
        while i < len(data) and data[i].isspace():
            i += 1
        if i < len(data):
            o, i = dec.raw_decode(data, i)
            objs.append(o)
    sst = read_capture(ROOT / "caller_vs_speaker").sst
    assert sst is not None
    ref = np.array([[[s["x"], s["y"], s["z"]] for s in o["src"]] for o in objs])
    np.testing.assert_array_equal(sst.xyz, ref)  # bit-exact, including -0.0
    assert (np.signbit(sst.xyz) == np.signbit(ref)).all()
    np.testing.assert_array_equal(sst.activity, [[s["activity"] for s in o["src"]] for o in objs])
    np.testing.assert_array_equal(sst.id, [[s["id"] for s in o["src"]] for o in objs])


def test_caller_only_tracks_lie_on_the_caller() -> None:
    sst = read_capture(ROOT / "caller_only", ARRAY_FRAME).sst
    assert sst is not None
    occupied = sst.id != 0
    err = wrap(np.degrees(sst.azimuth[occupied]) - 60.0, 360.0)
    assert occupied.sum() == 1160  # README: 1160 track-hops
    assert (np.abs(err) <= 10.0).mean() >= 0.95


def test_paper_extrinsic_turns_bearings_by_180_degrees() -> None:
    arr = read_capture(ROOT / "caller_vs_speaker", ARRAY_FRAME).sst
    base = read_capture(ROOT / "caller_vs_speaker", OdasConfig()).sst
    assert arr is not None and base is not None
    occ = arr.id != 0
    d = wrap(np.degrees(base.azimuth[occ] - arr.azimuth[occ]) - 180.0, 360.0)
    assert np.abs(d).max() < 1e-9
    np.testing.assert_allclose(base.elevation[occ], arr.elevation[occ], atol=1e-12)
    # The duplicate track 9 sits near 47 deg elevation: not near-vertical at the 70 deg default,
    # near-vertical with a 40 deg threshold.
    high = read_capture(ROOT / "caller_vs_speaker", OdasConfig(near_vertical_elevation=math.radians(40))).sst
    assert high is not None
    nine = high.id == 9
    assert base.near_vertical[nine].mean() < 0.05 and high.near_vertical[nine].mean() > 0.5
    # The first SSL message is the dummy (0, 0, 1) with E = 0: vertical and inactive.
    ssl = read_capture(ROOT / "caller_only").ssl
    assert ssl is not None and ssl.near_vertical[0].all() and ssl.inactive[0].all()


def test_audio_follows_the_track() -> None:
    audio = read_capture(ROOT / "caller_vs_speaker").audio
    assert audio is not None
    ts, x = audio.track(7)
    assert ts[0] == 258 and ts[-1] == 1492 and x.shape == (len(ts), 128)
    np.testing.assert_array_equal(x, audio.samples[ts - 1, 1, :])  # track 7 lives in slot 1
    assert np.abs(x).max() > 0.01
    with pytest.raises(ValueError):
        audio.track(0)


def test_malformed_capture_reports_errors_and_keeps_the_rest(tmp_path: Path) -> None:
    src = (ROOT / "caller_only" / "ssl.json").read_bytes()
    msgs = re.split(rb"(?<=\}\n)(?=\{)", src)
    assert len(msgs) == 1501
    broken = b"".join(msgs[:10]) + msgs[10][:100] + b"\x00garbage" + b"".join(msgs[11:20])
    (tmp_path / "ssl.json").write_bytes(broken)
    (tmp_path / "separated.raw").write_bytes(b"\x00" * 1030)
    cap = read_capture(tmp_path, channels=4)
    assert cap.ssl is not None and cap.sst is None
    assert cap.ssl.timestamp.tolist() == list(range(1, 11)) + list(range(12, 21))
    files = [e.file for e in cap.errors]
    assert files == ["ssl.json", "separated.raw"], cap.errors
    assert cap.errors[0].offset is not None and cap.errors[0].offset >= len(b"".join(msgs[:10]))
    assert "byte" in cap.errors[0].message
    assert cap.audio is not None and cap.audio.samples.shape == (1, 4, 128)


def test_bad_input_raises_odas_error(tmp_path: Path) -> None:
    with pytest.raises(core.OdasError, match="no ssl.json"):
        read_capture(tmp_path)
    with pytest.raises(ConfigError, match=r"\[odas\] invalid config sample_rate = -1"):  # refused when built
        OdasConfig(sample_rate=-1.0)
    with pytest.raises(core.OdasConfigError, match="sample_rate = -1"):  # the core checks it too
        core.read_odas_capture(str(ROOT / "caller_only"), config={"sample_rate": -1.0})
    with pytest.raises(core.OdasError, match="unknown config key `hop`"):
        core.parse_odas(b"", "ssl", config={"hop": 1})
    with pytest.raises(core.OdasError, match='kind = "x"'):
        core.parse_odas(b"", "x")
    with pytest.raises(core.OdasError, match="sample_bits = 24"):
        read_capture(ROOT / "caller_only", sample_bits=24)
