"""The potential-field expert: reaches a visible caller, respects the speed caps, stays put with no caller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acousticdiffusion.expert.potential import ExpertConfig, preferred_target, rollout, scene_expert, to_robot_frame
from acousticdiffusion.scenes.scene import Obstacle, Scene, SceneConfig, SceneSource, sample_scene

CFG = ExpertConfig()


def _src(role: str, x: float, y: float, cls: str = "caller_female") -> SceneSource:
    return SceneSource(role, cls, 0, 0, x, y, 1.0, 1.0)


def _caps_ok(poses: np.ndarray, start: tuple[float, float, float]) -> None:
    p = np.vstack([start, poses])
    v = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])) / CFG.dt
    w = np.abs(np.remainder(np.diff(p[:, 2]) + math.pi, 2 * math.pi) - math.pi) / CFG.dt
    assert v.max() <= CFG.v_max + 1e-9, v.max()
    assert w.max() <= CFG.w_max + 1e-9, w.max()


@pytest.mark.parametrize("bearing_deg", [0, 45, 120, 180, -90])
@pytest.mark.parametrize("rng_m", [2.0, 5.0])
def test_reaches_visible_caller_in_open_space(bearing_deg: float, rng_m: float) -> None:
    b = math.radians(bearing_deg)
    caller = (rng_m * math.cos(b), rng_m * math.sin(b))
    start = (0.0, 0.0, 0.0)
    poses, cmds = rollout(CFG, start, caller, [], steps=600)
    d = np.hypot(poses[:, 0] - caller[0], poses[:, 1] - caller[1])
    assert d[-1] <= CFG.stop_radius_m + 0.05  # arrived, and stopped short of the person
    _caps_ok(poses, start)
    # the 80-waypoint window heads toward the caller: distance decreases over the 8 s
    p80 = to_robot_frame(start, poses[:80, :2])
    assert np.hypot(p80[-1, 0] - caller[0], p80[-1, 1] - caller[1]) < rng_m - 0.5


def test_speed_caps_hold_on_random_scenes_with_obstacles() -> None:
    counts = {c: 2 for c in ("caller_female", "caller_male", "speech_female", "speech_male", "domestic", "laughter",
                             "music", "instrument", "telephone", "noise")}
    for seed in range(40):
        sc = sample_scene(SceneConfig(), counts, seed, seed)
        tgt = preferred_target(sc.sources)
        poses, _ = rollout(CFG, sc.start, None if tgt is None else (tgt.x, tgt.y), sc.obstacles)
        _caps_ok(poses, sc.start)
        assert poses.shape == (CFG.steps, 3)


def test_no_caller_stays_put() -> None:
    sc = Scene(0, 0, (_src("distractor", 3.0, 1.0, "music"), _src("distractor", -2.0, 2.0, "telephone")), (),
               (0.5, -0.5, 1.0), 5.0, "still", 1)
    traj = scene_expert(CFG, sc, sc.start)
    assert traj.shape == (80, 2)
    assert float(np.max(np.hypot(traj[:, 0], traj[:, 1]))) < 0.3


def test_obstacle_between_robot_and_caller_is_avoided() -> None:
    ob = Obstacle(2.0, 0.05, 0.4)
    poses, _ = rollout(CFG, (0.0, 0.0, 0.0), (4.5, 0.0), [ob], steps=400)
    clearance = np.hypot(poses[:, 0] - ob.x, poses[:, 1] - ob.y) - ob.radius
    assert clearance.min() > 0.05
    assert math.hypot(poses[-1, 0] - 4.5, poses[-1, 1]) <= CFG.stop_radius_m + 0.1


def test_preference_distress_caller_first_then_neutral_speech() -> None:
    comp = _src("competing", 1.0, 0.0, "speech_male")
    caller = _src("caller", -3.0, 0.0)
    assert preferred_target([comp, caller]) is caller
    assert preferred_target([comp, _src("distractor", 1, 1, "music")]) is comp
    assert preferred_target([_src("distractor", 1, 1, "music")]) is None


def test_bad_config_names_field() -> None:
    with pytest.raises(ValueError, match="v_max"):
        ExpertConfig(v_max=0.0)
