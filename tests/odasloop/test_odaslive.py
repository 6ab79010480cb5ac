"""With a real odaslive (``ODASLIVE`` or PATH): ``scripts/test.sh -m odas``. Deselected by default
(pyproject: ``-m 'not odas'``), so the default suite neither needs odaslive nor skips for it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.odas


def test_odas_loop_caller_only_seed0_runs_end_to_end_and_writes_its_report(tmp_path: Path) -> None:
    from acousticdiffusion import cli

    assert cli.main(["odas-loop", "--scene", "caller_only", "--seed", "0", "--out", str(tmp_path)]) == 0
    for ctl in ("runtime", "odas-goal"):
        d = tmp_path / "caller_only" / "seed0" / ctl
        res = json.loads((d / "trial.json").read_text())
        assert (d / "trial.png").is_file() and (d / "odas.cfg").is_file()
        assert res["odas_generations"][0]["sst_messages"] >= 40 * 125
        assert res["odas"]["caller_tracked"] > 0 and res["approach"]["final_distance_m"] >= 0
        assert res["tracks"] and any(t["source"] == "caller" for t in res["tracks"].values())
    assert (tmp_path / "table6.md").is_file()
    rt = json.loads((tmp_path / "caller_only" / "seed0" / "runtime" / "trial.json").read_text())
    assert rt["runtime_exit"] == 0 and rt["plans"] > 0


def test_a_killed_odaslive_is_restarted_and_counted(tmp_path: Path) -> None:
    from acousticdiffusion.odasloop.scene import resolve_scene
    from acousticdiffusion.odasloop.trial import TrialSettings, run_trial

    res = run_trial(resolve_scene("caller_only"), TrialSettings(controller="odas-goal", pace="lockstep", duration_s=8.0,
                                                                kill_odas_at_s=3.0), tmp_path)
    assert res["odas_restarts"] == 1 and len(res["odas_generations"]) == 2
    assert res["odas_generations"][1]["sst_messages"] > 0 and res["pacing"]["blocks"] == 80


def test_corpus_scene_is_deterministic_in_lockstep(tmp_path: Path) -> None:
    """Recording a corpus scene twice gives the same odaslive output (what makes the corpus reproducible)."""
    from acousticdiffusion.odasloop.corpus import CorpusSpec, read_scene, record_scene
    from acousticdiffusion.odasloop.odaslive import find_odaslive

    spec = CorpusSpec(scenes=1, duration_s=4.0)
    a = record_scene(0, spec, tmp_path / "a", find_odaslive())
    b = record_scene(0, spec, tmp_path / "b", find_odaslive())
    sa, sb = read_scene(tmp_path / "a" / "scenes" / a["id"]), read_scene(tmp_path / "b" / "scenes" / b["id"])
    assert sa.sst == sb.sst and sa.ssl == sb.ssl and (sa.separated == sb.separated).all()
