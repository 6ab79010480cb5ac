"""A training window's occupancy channel: what the simulated lidar sees of the scene from the window pose."""

from __future__ import annotations

import math

import numpy as np

from acousticdiffusion.dataset.episode import simulate_episode
from acousticdiffusion.dataset.shards import scene_seed
from acousticdiffusion.dataset.windows import batch_inputs
from acousticdiffusion.scenes.scene import sample_scene
from acousticdiffusion.windows import layout as L
from synth_helpers import library, needs_espeak


@needs_espeak
def test_the_window_shows_the_obstacles_the_lidar_sees_from_its_pose(tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "train")
    counts = {c: lib.count(c) for c in lib.audio}
    sc = next(s for i in range(60) if len((s := sample_scene(cfg.scene, counts, scene_seed(1, "train", i), i)).obstacles) >= 2)
    ep = simulate_episode(sc, lib, cfg.sim, cfg.expert, cfg.odas)
    w = batch_inputs(ep, cfg.windows, cfg.odas, lib.speech_threshold, lib.beta, cfg.lidar)
    occ = w.arrays["occupancy"]
    assert occ.shape == (L.BEV_SIZE, L.BEV_SIZE) and set(np.unique(occ)) <= {0.0, 1.0}
    x, y, yaw = w.pose
    iy, ix = np.nonzero(occ)
    cx = (ix - L.BEV_SIZE / 2 + 0.5) * L.BEV_RESOLUTION
    cy = (iy - L.BEV_SIZE / 2 + 0.5) * L.BEV_RESOLUTION
    ox, oy = x + math.cos(yaw) * cx - math.sin(yaw) * cy, y + math.sin(yaw) * cx + math.cos(yaw) * cy
    d = np.array([[math.hypot(a - o.x, b - o.y) - o.radius for o in sc.obstacles] for a, b in zip(ox, oy)])
    assert d.size == 0 or np.all(d.min(axis=1) < 0.3)  # every marked cell is on an obstacle's surface
    visible = [o for o in sc.obstacles if math.hypot(o.x - x, o.y - y) - o.radius < cfg.lidar.max_range_m - 0.3]
    assert (occ.sum() > 0) == bool(visible)
    blind = batch_inputs(ep, cfg.windows, cfg.odas, lib.speech_threshold, lib.beta)
    assert blind.arrays["occupancy"].sum() == 0 and np.array_equal(blind.arrays["bev"], w.arrays["bev"])
