"""MCAP of a replay (``export-mcap`` and ``replay --mcap``), read back with the ``mcap`` reader: channels,
schemas, message counts per channel against the run log, timestamps on the ODAS time base."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion import cli
from acousticdiffusion.odas.observations import SstObs
from acousticdiffusion.runtime.runlog import read_plans
from acousticdiffusion.runtime.viz import topics as T
from acousticdiffusion.runtime.viz.export_cli import export_run_log
from viz_helpers import HOLD, ShortRun, decoder
from mcap.reader import make_reader


Schemas = dict[str, str]
Messages = dict[str, list[tuple[int, bytes]]]


def read_mcap(path: Path, classes: dict | None = None) -> tuple[Schemas, Messages, dict[str, dict[str, str]]]:  # type: ignore[type-arg]
    """topic -> schema name, topic -> [(log_time, data)] in file order, metadata name -> values;
    ``classes`` (given) gets topic -> the protobuf class of the channel's schema."""
    schemas: dict[str, str] = {}
    msgs: Messages = defaultdict(list)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            schemas[channel.topic] = schema.name
            if classes is not None and schema.encoding == "protobuf" and channel.topic not in classes:
                classes[channel.topic] = decoder(schema.name, schema.data)
            msgs[channel.topic].append((message.log_time, message.data))
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None  # a finished file, with its summary
    counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts == {t: len(v) for t, v in msgs.items()}
    return schemas, msgs, meta


def ns(t: float) -> int:
    return int(round(t * 1e9))


def check_against_run_log(path: Path, run: ShortRun, classes: dict | None = None,  # type: ignore[type-arg]
                          live_latency: bool = True) -> Messages:
    """``live_latency``: the plans carry the run log's latencies (export-mcap), not the replay's."""
    schemas, msgs, _ = read_mcap(path, classes)
    plans = read_plans(run.folder)
    assert any(p["type"] == "hold" for p in plans) and any(p["type"] == "path" for p in plans)
    expected = {t for t in T.SCHEMAS if t not in (T.CANDIDATES, T.TRUTH)}  # no candidates yet; a run log has no truth
    assert set(schemas) == expected
    assert schemas == {t: T.SCHEMAS[t] for t in expected}
    for topic in T.PER_PLAN:
        assert len(msgs[topic]) == len(plans), topic
        assert [at for at, _ in msgs[topic]] == [ns(p["t"]) for p in plans], topic
    for topic in T.PER_TICK:
        assert len(msgs[topic]) == run.ticks, topic
    assert len(msgs[T.DRIVEN]) == run.ticks // T.DRIVEN_EVERY
    # the plan channel carries the logged plan (less its path) at the plan's ODAS time
    for (_, data), p in zip(msgs[T.PLAN], plans):
        got = json.loads(data)
        assert got["seq"] == p["seq"] and got["type"] == p["type"] and got["reason"] == p["reason"]
        assert got["stages_ms"].keys() == p["stages_ms"].keys()
        if live_latency:
            assert got["stages_ms"] == p["stages_ms"]
    # ticks: stamped with their ODAS time, 10 Hz, inside the span of the logged SST timestamps
    sst_t = [o.timestamp * run.hop_s for o in run.inputs if isinstance(o, SstObs)]
    ticks = [json.loads(d) for _, d in msgs[T.TICK]]
    assert [at for at, _ in msgs[T.TICK]] == [ns(tk["t"]) for tk in ticks]
    assert all(b["k"] > a["k"] for a, b in zip(ticks, ticks[1:]))
    assert all(abs(tk["t"] - tk["k"] * 0.1) < 1e-6 for tk in ticks)
    assert min(sst_t) - 0.1 <= ticks[0]["t"] and ticks[-1]["t"] <= max(sst_t) + 1e-9
    for topic in (*T.BELIEF.values(), T.TF, T.TRACKS, T.SSL):
        assert [at for at, _ in msgs[topic]] == [at for at, _ in msgs[T.TICK]], topic
    # the hold is in the log with its reason, at the ODAS time of the last tick before it
    logs = [(at, d) for at, d in msgs[T.LOG]]
    assert any(HOLD.encode() in d for _, d in logs)
    assert any(b"planning resumes" in d for _, d in logs)
    return msgs


def test_export_mcap_of_a_run_log_matches_it(short_run: ShortRun, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    summary = export_run_log(short_run.folder, out)
    assert summary["identical"] and out.is_file() and not (tmp_path / "run.mcap.partial").exists()
    classes: dict = {}  # type: ignore[type-arg]
    msgs = check_against_run_log(out, short_run, classes)
    _, _, meta = read_mcap(out)
    assert meta["acousticdiffusion"]["source"] == "export-mcap"
    # the grid is the belief the policy saw, 0..255 for -1..0: its most believed cell 255
    grid = classes[T.BELIEF["attract"]].FromString(msgs[T.BELIEF["attract"]][-1][1])
    cells = np.frombuffer(grid.data, dtype=np.uint8).reshape(-1, grid.column_count)
    assert cells.shape == (64, 64) and cells.max() == 255 and cells.min() < 255 and grid.frame_id == T.BASE_FRAME
    # the path of the last plan, in odom: its first point is near where the robot stood (standing still: the origin)
    plans = read_plans(short_run.folder)
    paths = classes[T.PATH]
    last = paths.FromString(msgs[T.PATH][-1][1])
    assert len(last.poses) == len(plans[-1]["path"]) and last.frame_id == T.ODOM_FRAME
    x0, y0 = plans[-1]["path"][0]
    assert math.isclose(last.poses[0].position.x, x0, abs_tol=1e-6) and math.isclose(last.poses[0].position.y, y0, abs_tol=1e-6)
    hold = next(i for i, p in enumerate(plans) if p["type"] == "hold")
    assert len(paths.FromString(msgs[T.PATH][hold][1]).poses) == 0
    assert ns(grid.timestamp.seconds + grid.timestamp.nanos * 1e-9) == msgs[T.BELIEF["attract"]][-1][0]


def test_export_refuses_to_overwrite_and_names_a_missing_run_log(short_run: ShortRun, tmp_path: Path, caplog) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep")
    assert cli.main(["export-mcap", str(short_run.folder), "--out", str(out)]) == 2
    assert out.read_bytes() == b"keep" and "--force" in caplog.text
    assert cli.main(["export-mcap", str(tmp_path / "nope")]) == 2
    assert "is not a run log" in caplog.text


def test_replay_command_records_mcap_in_its_output_folder(short_run: ShortRun, tmp_path: Path) -> None:
    assert cli.main(["replay", str(short_run.folder), "--out", str(tmp_path), "--mcap"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["identical"] and summary["mcap"] == str(tmp_path / "run.mcap")
    check_against_run_log(tmp_path / "run.mcap", short_run, live_latency=False)
    # a second replay into the same folder keeps the first recording
    assert cli.main(["replay", str(short_run.folder), "--out", str(tmp_path), "--mcap"]) == 2


@pytest.mark.parametrize("text", ["-1", "70000", "x"])
def test_bad_foxglove_port_is_a_clear_error(text: str) -> None:
    import argparse

    from acousticdiffusion.runtime.viz.options import port_number

    with pytest.raises(argparse.ArgumentTypeError, match="--foxglove"):
        port_number(text)
