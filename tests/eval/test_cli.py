"""``acousticdiffusion eval``: ablations, baselines as planners, the closed loop, and the quick report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from acousticdiffusion import cli
from acousticdiffusion.eval.ablation import ABLATIONS, ROLE_FEATURES, prior_readout
from acousticdiffusion.eval.baselines import LETHAL, GridBaseline, robot_costmap
from acousticdiffusion.eval.closed_loop import plan_error_deg
from acousticdiffusion.field import ATTRACT
from acousticdiffusion.runtime.core import Plan
from acousticdiffusion.scenes.scene import Obstacle
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.builder import TrackView, WindowInputs
from synth_helpers import needs_espeak


def _windows(n: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {name: rng.random((n, *shape)).astype(dtype) for name, (shape, dtype) in L.ARRAYS.items()
            if name in ("bev", "doa", "ego_pose", "readout", "latent", "latent_mask", "occupancy")}


def test_ablations_remove_exactly_their_inputs() -> None:
    w = _windows()
    full = ABLATIONS["full"](w)
    assert all(np.array_equal(full[k], w[k]) for k in w)
    nos = ABLATIONS["no_speech_prior"](w)
    assert np.all(nos["doa"][..., ROLE_FEATURES] == 0) and np.all(nos["latent"] == 0) and np.all(nos["latent_mask"] == 0)
    assert np.all(nos["bev"][:, [ATTRACT, 3 + ATTRACT]] == 0)
    assert np.array_equal(nos["bev"][:, 0], w["bev"][:, 0])  # the agnostic belief stays
    assert np.array_equal(nos["readout"][:, ATTRACT], np.broadcast_to(prior_readout()[ATTRACT], (3, 10)))
    assert np.array_equal(nos["ego_pose"], w["ego_pose"])
    noo = ABLATIONS["no_odas_zero"](w)
    assert np.all(noo["doa"] == 0) and np.all(noo["bev"] == 0) and np.all(noo["readout"] == 0)
    assert np.array_equal(noo["latent"], w["latent"])
    past = ABLATIONS["past_motion_only"](w)
    assert np.array_equal(past["ego_pose"], w["ego_pose"]) and np.all(past["doa"] == 0) and np.all(past["latent"] == 0)
    lat = ABLATIONS["recognizer_latent"](w)
    assert np.all(lat["latent"] == 0) and np.array_equal(lat["doa"], w["doa"])
    assert np.array_equal(w["bev"], _windows()["bev"])  # the input is never modified in place
    from acousticdiffusion.eval.ablation import OCCUPANCY_ABLATION

    occ = OCCUPANCY_ABLATION[1](w)
    assert np.all(occ["occupancy"] == 0) and all(np.array_equal(occ[k], w[k]) for k in w if k != "occupancy")
    assert all(np.array_equal(full["occupancy"], a["occupancy"]) for a in (nos, noo, past, lat))


def test_prior_readout_is_an_empty_field() -> None:
    r = prior_readout()
    assert r.shape == (3, 10) and np.allclose(r[:, :2], 0.0) and np.all(r[:, 5] == 0.0)  # centred, no confidence


def _window(tracks: tuple[TrackView, ...], preferred: int | None, pose=(0.0, 0.0, 0.0)) -> WindowInputs:  # type: ignore[no-untyped-def]
    return WindowInputs(0, 0.0, pose, {}, preferred, tracks)


@pytest.mark.parametrize("kind", ["astar", "rrtstar"])
def test_baselines_plan_to_the_preferred_tracks_direction_around_obstacles(kind: str) -> None:
    wall = Obstacle(0.6, 0.0, 0.15)  # right in front of the robot
    pl = GridBaseline(kind, lambda: [wall])
    tracks = (TrackView(3, 0.0, 1.0, True, 0.9), TrackView(5, 2.0, 1.0, False, 0.0))
    res = pl.plan(_window(tracks, 3), np.random.default_rng(0))
    assert res.path.shape[0] >= 2 and res.source == pytest.approx((1.0, 0.0))
    assert np.linalg.norm(res.path[-1] - np.array([1.0, 0.0])) < 0.15
    d = np.hypot(res.path[:, 0] - wall.x, res.path[:, 1] - wall.y)
    assert d.min() > wall.radius  # it goes around
    assert pl.plan(_window(tracks, None), np.random.default_rng(0)).path.shape == (0, 2)  # no preferred track: wait


def test_costmap_is_in_the_robot_frame() -> None:
    cm = robot_costmap((2.0, 1.0, math.pi / 2), [Obstacle(2.0, 3.0, 0.2)], inflation_m=0.0)
    # 2 m straight ahead of a robot facing +y: robot-frame (2, 0) -> col 70, row 50
    assert cm[50, 70] == LETHAL and cm[50, 30] == 0 and cm[70, 50] == 0


def test_closed_loop_error_of_a_plan() -> None:
    path = np.stack([np.linspace(0, 1, 80), np.zeros(80)], axis=1).astype(np.float32)
    p = Plan(0, 0, 0.0, (1.0, 1.0, math.pi / 2), path, False, "", "x")
    assert plan_error_deg(p, (1.0, 5.0)) == pytest.approx(0.0, abs=1e-6)  # facing the caller, path ahead
    assert plan_error_deg(p, (5.0, 1.0)) == pytest.approx(90.0)
    still = Plan(1, 0, 0.0, (0.0, 0.0, 0.0), np.zeros((0, 2), np.float32), True, "hold", "x")
    assert plan_error_deg(still, (-3.0, 0.0)) == pytest.approx(180.0)  # a hold points where the robot faces


@needs_espeak
def test_eval_quick_writes_every_table_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "docs"
    assert cli.main(["eval", "--quick", "--val", str(tmp_path / "val"), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    # the default draws with the one-step student; the same planner with its DDIM-16 teacher beside it
    assert set(res["table5"]) == {"acousticdiffusion", "ad_ddim", "ad_paper", "astar", "rrtstar"}
    assert set(res["offline"]["models"]) == {"policy [onestep]", "policy", "policy-occ [onestep]", "policy-occ",
                                             "policy-eps"}  # (results.json sorts keys)
    assert res["offline"]["models"]["policy [onestep]"]["sampler"] == "onestep"
    assert res["offline"]["models"]["policy"]["sampler"] == "ddim16"
    assert res["offline"]["models"]["policy-occ"]["occupancy"] and not res["offline"]["models"]["policy"].get("occupancy")
    assert res["offline"]["table4"]["model"] == "policy [onestep]" and res["offline"]["table4"]["sampler"] == "onestep"
    assert [t["model"] for t in res["offline"]["table4_more"]] == ["policy"]  # its DDIM-16 teacher beside it
    for name, row in res["table5"].items():
        assert row["trials"] == 2 and row["plans"] > 5 and math.isfinite(row["mean_error_deg"]), name
    assert set(res["offline"]["table4"]["rows"]) == set(ABLATIONS)  # the blind default: no occupancy row
    md = (out / "results.md").read_text()
    for title in ("Table II", "Table III", "Table IV", "Table V", "Quick smoke run"):
        assert title in md
    assert "consistency" in res["figures"] and "Time pressed into obstacles" in md
    assert "| No occupancy:" not in md  # that row is for a default that reads the grid
    assert "with the DDIM-16 teacher (ours)" in md and "One-step student against its DDIM-16 teacher" in md
    # the runtime's default first in Table III, whatever the JSON's key order
    assert md.index("| policy [onestep] (sample, onestep) |") < md.index("| policy-occ [onestep] (sample, onestep) |")
    for png in res["figures"].values():
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_eval_keeps_the_sections_other_commands_write(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from acousticdiffusion.eval.cli import kept_sections

    p = tmp_path / "results.md"
    assert kept_sections(p) == ""
    p.write_text("# Results\n\n### Table III\nold\n\n### Table VI: real ODAS in the loop\nrows\n")
    assert kept_sections(p) == "\n### Table VI: real ODAS in the loop\nrows\n"
    p.write_text("# Results\n\n### Table III\nold\n")
    assert kept_sections(p) == ""
    p.write_text("# Results\n\n### Table V\nold\n\n### Issue 14: bars\nb\n\n### Table VI: x\nrows\n")
    assert kept_sections(p) == "\n### Issue 14: bars\nb\n\n### Table VI: x\nrows\n"
