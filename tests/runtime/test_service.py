"""The live runtime over loopback: ODAS emulated from a real capture, odometry over UDP, paths over UDP.

One session, scripted: the capture streams at real time with a reconnect at 4 s (sockets closed and
reopened, timestamps continue); odometry stops from 7.0 s to 8.5 s; after the capture ends, ODAS
"restarts" (a fresh stream whose timeStamps start at 1 again). Then the run log is replayed offline.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from acousticdiffusion import cli
from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.odas.emulate import EmulatorSettings
from acousticdiffusion.runtime.candidates import CandidateConfig
from acousticdiffusion.runtime.config import LoopConfig, RuntimeConfig
from acousticdiffusion.runtime.loopback import run_loopback
from acousticdiffusion.runtime.replay_cli import replay_run_log

CAPTURE = default_captures_dir() / "caller_only"
pytestmark = pytest.mark.skipif(not CAPTURE.is_dir(), reason="ODAS captures not found")
ODOM_GAP = (7.0, 8.5)
PLANNED = ("path", "stay", "rotate")
"""What the planner answers (a stay: no caller recognized yet); holds come from the watchdog."""


@pytest.fixture(scope="module")
def session(tmp_path_factory):  # type: ignore[no-untyped-def]
    run_dir = tmp_path_factory.mktemp("live") / "run"
    # a plan blocks the loop thread, so a hold is published at most one plan late: K = 1 keeps a plan as
    # cheap as the paper's one draw (about 0.25 s even on the loaded 2-core VM; K = 4 took 0.7 s there)
    cfg = RuntimeConfig(runtime=LoopConfig(log_dir="", status_every_s=2.0), candidates=CandidateConfig(k=1))
    res = run_loopback(cfg, [(CAPTURE, EmulatorSettings(reconnect_at=(500,))), (CAPTURE, EmulatorSettings(max_hops=375))],
                       run_dir=run_dir, odom_gap=ODOM_GAP)
    return {"svc": res.service, "msgs": res.messages, "t0": res.t0, "odom_sent": res.odom_sent, "run_dir": run_dir,
            "first": res.streams[0], "restart_at": res.stream_started[1]}


def test_streams_plans_with_field_and_source_estimates(session) -> None:  # type: ignore[no-untyped-def]
    plans = [m for _, m in session["msgs"] if m["type"] in ("path", "stay")]  # a stay: no caller recognized yet
    paths = [m for m in plans if m["type"] == "path"]
    assert len(plans) >= 12  # (how many are paths depends on when the live recognizer first hears the caller)
    assert all(m["path"] == [] and m["reason"].startswith("stay") for m in plans if m["type"] == "stay")
    assert all(len(m["path"]) == 80 for m in paths)
    p = plans[-1]
    assert len(p["pose"]) == 3 and p["planner"] == "acousticdiffusion"
    assert set(p["field"]) == {"x", "y", "bearing", "range", "confidence"} and len(p["source"]) == 2
    assert session["svc"].errors == 0


def test_stale_odometry_holds_within_half_a_second_and_recovers(session) -> None:  # type: ignore[no-untyped-def]
    t0 = session["t0"]
    last_before = max(t for t in session["odom_sent"] if t - t0 < ODOM_GAP[0])
    holds = [(t, m) for t, m in session["msgs"] if m["type"] == "hold" and "odometry" in m["reason"]
             and t > last_before]
    assert holds, "no odometry hold published"
    assert holds[0][0] - last_before < 0.5
    resumed = [t for t, m in session["msgs"] if m["type"] in PLANNED and t > holds[0][0]]
    assert resumed and resumed[0] - (t0 + ODOM_GAP[1]) < 1.5


def test_reconnect_and_odas_restart_do_not_stop_planning(session) -> None:  # type: ignore[no-untyped-def]
    assert session["first"].connections == 2
    svc = session["svc"]
    assert svc.timebase.restarts >= 1  # the second stream's timeStamps started again at 1
    after_restart = [m for t, m in session["msgs"] if m["type"] in PLANNED and t > session["restart_at"] + 0.5]
    assert after_restart, "no plan after the ODAS restart"
    ks = [m["k"] for _, m in session["msgs"] if m["type"] in PLANNED]
    assert ks == sorted(ks)  # ticks keep increasing across the restart
    kinds = [json.loads(line)["type"] for line in (session["run_dir"] / "inputs.jsonl").read_text().splitlines()]
    assert kinds.count("reset") == 1  # the restart dropped the old track ids' recognitions


def test_run_log_replays_bit_for_bit(session, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    run_dir = session["run_dir"]
    assert {"meta.json", "inputs.jsonl", "plans.jsonl", "separated.raw", "latency.json"} <= {p.name for p in run_dir.iterdir()}
    rep = replay_run_log(run_dir, tmp_path)
    assert rep["identical"] and rep["plans"] == rep["recorded"] > 10
    lat = json.loads((run_dir / "latency.json").read_text())
    recorded = [json.loads(line) for line in (run_dir / "plans.jsonl").read_text().splitlines()]
    assert lat["stages"]["tick"]["count"] > 100
    assert lat["stages"]["denoiser"]["count"] == sum(p["type"] in ("path", "stay", "rotate") for p in recorded)  # every sampled plan
    # seeds are a capture option: a run log replays with the seed it ran with
    assert cli.main(["replay", str(run_dir), "--seeds", "0-1", "--out", str(tmp_path / "seeds")]) == 2


def test_a_slow_plan_is_not_read_as_silent_inputs(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """On a loaded CPU one replan can take longer than ``odom_stale_s`` (0.3 s) while the odometry
    sender and ODAS go on. What arrived during the plan proves them alive: health is judged when the
    inputs are taken, so the service must keep planning instead of holding after every replan (the
    demo once drove 0.01 m in 10 s this way)."""
    import time

    from acousticdiffusion.runtime.candidates import CandidatePlanner
    from acousticdiffusion.runtime.planner import PolicyPlanner

    for cls in (PolicyPlanner, CandidatePlanner):  # the default (candidates) and the one-draw planner
        def slow_plan(self, *args, _plan=cls.plan, **kwargs):  # type: ignore[no-untyped-def]
            time.sleep(0.5)
            return _plan(self, *args, **kwargs)

        monkeypatch.setattr(cls, "plan", slow_plan)
    cfg = RuntimeConfig(runtime=LoopConfig(log_dir="", status_every_s=60.0), candidates=CandidateConfig(k=1))
    res = run_loopback(cfg, [(CAPTURE, EmulatorSettings(max_hops=500))])
    paths = [(t, m) for t, m in res.messages if m["type"] in ("path", "stay", "rotate")]  # the planner's answers
    last_path = paths[-1][0] if paths else 0.0
    stale_holds = [m["reason"] for t, m in res.messages if m["type"] == "hold" and t < last_path  # while streaming
                   and ("no odometry" in m["reason"] or "no ODAS message" in m["reason"])]
    assert len(paths) >= 4
    assert not stale_holds, stale_holds
