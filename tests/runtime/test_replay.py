"""``acousticdiffusion replay`` over the real ODAS captures with the shipped models, the torch-free
import path of the runtime, and the end-to-end demo command."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion import cli
from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.runtime.build import build_core, load_stage
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.runtime.replay import caller_truth, capture_inputs, run_inputs, tick_errors
from acousticdiffusion.windows.observations import OdomObs

CAPTURES = default_captures_dir()
needs_captures = pytest.mark.skipif(not CAPTURES.is_dir(), reason="ODAS captures not found")
TURN_DEG_S = 15.0  # rotating_caller: the caller sweeps +15 deg/s in the array frame = the robot turning at -15 deg/s


def turning_odometry() -> list[OdomObs]:
    return [OdomObs(float(t), 0.0, 0.0, -math.radians(TURN_DEG_S) * float(t)) for t in np.arange(0.0, 12.2, 0.02)]


def replay(name: str, odometry: list[OdomObs] | None = None, cfg: RuntimeConfig | None = None):  # type: ignore[no-untyped-def]
    cfg = cfg or RuntimeConfig()
    stage = load_stage(cfg)
    core = build_core(cfg, stage)
    folder = CAPTURES / name
    plans = run_inputs(core, capture_inputs(folder, cfg.odas, stage, odometry))
    return plans, caller_truth(folder, cfg.odas, odometry)


@needs_captures
@pytest.mark.parametrize("name", ["caller_only", "caller_vs_phone", "caller_vs_speaker"])
def test_replay_heads_for_the_caller(name: str) -> None:
    plans, truth = replay(name)
    err = tick_errors(plans, truth)
    assert err.size >= 80
    assert np.mean(err <= 30.0) >= 0.80, f"{name}: within 30 deg in {np.mean(err <= 30):.0%} of ticks; errors {np.round(err[::5])}"


@needs_captures
def test_replay_with_a_competing_speaker_prefers_the_caller_once_recognized() -> None:
    """From 3.6 s (the caller recognized as distressed) until the voices stop, the path points at the
    caller in at least 85 % of ticks and never at the calm speaker."""
    plans, truth = replay("caller_vs_speaker")
    err = tick_errors(plans, truth, after_s=3.6)
    during = err[: int((9.9 - 3.6) * 10)]
    assert np.mean(during <= 30.0) >= 0.85, np.round(during[::5])
    speaker = math.remainder(math.radians(-100.0) + math.pi, 2 * math.pi)  # array-frame -100 deg, robot frame
    heads = [p.heading for p in plans if not p.hold and p.heading is not None and 3.6 <= p.t <= 9.9]
    assert all(abs(math.remainder(h - speaker, 2 * math.pi)) > math.radians(45.0) for h in heads)


@needs_captures
def test_the_recognized_caller_is_the_target_even_where_the_belief_peaks_on_the_calm_speaker() -> None:
    """With the corpus-fitted recognizer the caller is preferred from 2.6 s, while the belief holds the
    calm speaker (localized more often) and the caller's activity flickers out of most ticks: the
    target term and the silent-caller rule keep the paths on the caller, also after both voices stop."""
    import dataclasses

    base = RuntimeConfig()
    odas_rec = dataclasses.replace(base, runtime=dataclasses.replace(base.runtime, recognizer="recognizer/embedded-odas"))
    plans, truth = replay("caller_vs_speaker", cfg=odas_rec)
    err = tick_errors(plans, truth)
    assert np.mean(err <= 30.0) >= 0.90, np.round(err[::5])
    late = [p for p in plans if not p.hold and p.t is not None and p.t > 10.5]
    assert late and all(p.action == "path" for p in late)  # the voices stopped at 9.9 s: it drives on
    off = dataclasses.replace(odas_rec, candidates=dataclasses.replace(odas_rec.candidates, target_weight=0.0,
                                                                       silent_keep_s=0.0))
    plans, truth = replay("caller_vs_speaker", cfg=off)
    assert np.mean(tick_errors(plans, truth) <= 30.0) < 0.85  # what the two rules lift (70 % here)


@needs_captures
def test_an_early_first_recognition_turns_the_robot_to_the_caller_sooner() -> None:
    """caller_vs_phone with ``embedded-odas``: the caller's young track reads as non-speech at its first
    0.5 s decision; an early decision after 0.25 s, which may only open the gate, opens it."""
    import dataclasses

    base = RuntimeConfig()
    odas_rec = dataclasses.replace(base, runtime=dataclasses.replace(base.runtime, recognizer="recognizer/embedded-odas",
                                                                     recognizer_first_s=0.0))
    early = dataclasses.replace(odas_rec, runtime=dataclasses.replace(odas_rec.runtime, recognizer_first_s=0.25))
    rates = []
    for cfg in (odas_rec, early):
        plans, truth = replay("caller_vs_phone", cfg=cfg)
        rates.append(float(np.mean(tick_errors(plans, truth) <= 30.0)))
    assert rates[1] >= 0.95 and rates[1] > rates[0], rates  # measured 0.90 -> 1.00


@needs_captures
def test_replay_follows_a_caller_while_the_robot_turns() -> None:
    plans, truth = replay("rotating_caller", turning_odometry())
    err = tick_errors(plans, truth)
    assert np.mean(err <= 30.0) >= 0.80, np.round(err[::5])
    # the caller sweeps 180 deg through the robot frame; the published heading sweeps with it
    heads = [(p.t, p.heading) for p in plans if not p.hold and p.heading is not None and p.t > 3.0]
    t, h = np.array(heads).T
    slope = np.polyfit(t, np.degrees(np.unwrap(h)), 1)[0]
    assert 10.0 < slope < 20.0  # deg/s, the caller moves at 15


@needs_captures
def test_replay_command_writes_plans_plot_and_summary(tmp_path: Path) -> None:
    assert cli.main(["replay", "caller_vs_phone", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["plans"] >= 15 and s["scored_ticks"] >= 80 and 0.0 <= s["within_30deg"] <= 1.0
    lines = (tmp_path / "plans.jsonl").read_text().splitlines()
    assert len(lines) == s["plans"] and json.loads(lines[-1])["type"] in ("path", "hold")
    assert (tmp_path / "replay.png").read_bytes()[:4] == b"\x89PNG"


@needs_captures
def test_replay_scores_each_sampling_seed(tmp_path: Path) -> None:
    assert cli.main(["replay", "caller_vs_phone", "--out", str(tmp_path), "--seeds", "0-1"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    per = s["seeds"]["per_seed"]
    assert [p["seed"] for p in per] == [0, 1]
    assert per[0]["within_30deg"] == s["within_30deg"]  # the configured seed is 0
    assert s["seeds"]["within_30deg_min"] == min(p["within_30deg"] for p in per)
    # seed 1 scores what a plain replay configured with seed 1 scores
    cfg = tmp_path / "seed1.toml"
    cfg.write_text("[runtime]\nseed = 1\n")
    assert cli.main(["replay", "caller_vs_phone", "--out", str(tmp_path / "one"), "--config", str(cfg)]) == 0
    assert json.loads((tmp_path / "one" / "summary.json").read_text())["within_30deg"] == per[1]["within_30deg"]


@pytest.mark.parametrize("text, seeds", [("0-3", [0, 1, 2, 3]), ("0,5", [0, 5]), ("7", [7])])
def test_seed_lists_parse(text: str, seeds: list[int]) -> None:
    from acousticdiffusion.runtime.replay_cli import _seed_list

    assert _seed_list(text) == seeds


@pytest.mark.parametrize("text", ["a-b", "3-1", "", "-1"])
def test_bad_seed_lists_are_clear_errors(text: str) -> None:
    import argparse

    from acousticdiffusion.runtime.replay_cli import _seed_list

    with pytest.raises(argparse.ArgumentTypeError, match="--seeds"):
        _seed_list(text)


def test_replay_of_a_missing_folder_is_a_clear_error(tmp_path: Path, caplog) -> None:  # type: ignore[no-untyped-def]
    assert cli.main(["replay", str(tmp_path / "nope")]) == 2
    assert "no capture folder" in caplog.text


@needs_captures
def test_runtime_never_imports_torch_or_transformers(tmp_path: Path) -> None:
    code = f"""
import sys
from acousticdiffusion.runtime.service import RuntimeService
from acousticdiffusion.runtime import run_cli, replay_cli
from acousticdiffusion.runtime.replay_cli import replay_capture
from pathlib import Path
s = replay_capture(Path({str(CAPTURES / 'caller_only')!r}), Path({str(tmp_path)!r}), None, None, 3.0)
assert s["plans"] > 10
bad = sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'transformers'))
print('IMPORTED', bad)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "IMPORTED []" in out.stdout
