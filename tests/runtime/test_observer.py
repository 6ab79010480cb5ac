"""The core's observer hook: told of every input with its plans and the newest tick; it changes no plan."""

from __future__ import annotations

import numpy as np
from acousticdiffusion.runtime.build import build_core, load_stage
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.windows.layout import BEV_LOGODDS_SCALE
from viz_helpers import ShortRun


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[object, list, object]] = []  # type: ignore[type-arg]
        self.beliefs: dict[int, np.ndarray] = {}
        self.closed = False

    def on_push(self, obs, plans, tick) -> None:  # type: ignore[no-untyped-def]
        self.calls.append((obs, plans, tick))
        if tick is not None:
            self.beliefs[tick.k] = tick.belief()

    def close(self) -> None:
        self.closed = True


def test_the_observer_sees_every_input_plan_and_tick_and_changes_nothing(short_run: ShortRun) -> None:
    cfg = RuntimeConfig()
    stage = load_stage(cfg)
    rec = Recorder()
    watched, plain = build_core(cfg, stage, observer=rec), build_core(cfg, stage)
    plans_w, plans_p = [], []
    windows = {}
    for obs in short_run.inputs:
        got = watched.push(obs)
        plans_w += got
        plans_p += plain.push(obs)
        if any(not p.hold for p in got):
            windows[watched.last_window.k] = watched.last_window.arrays["bev"]
    assert [p.path.tolist() for p in plans_w] == [p.path.tolist() for p in plans_p] and plans_w
    assert [c[0] for c in rec.calls] == list(short_run.inputs)
    assert [p for c in rec.calls for p in c[1]] == plans_w
    ticks = [c[2] for c in rec.calls if c[2] is not None]
    assert len(ticks) <= watched.ticks_applied and all(b.k > a.k for a, b in zip(ticks, ticks[1:]))
    assert ticks[-1].k == watched.last_window.k or ticks[-1].k > watched.last_window.k
    assert any(t.held for t in ticks) and any(t.tracks for t in ticks)
    # the belief the observer renders at a planning tick is the one the policy saw, channel by channel
    for k, bev in windows.items():
        view = rec.beliefs[k]
        norm = np.clip((view - view.reshape(3, -1).max(axis=1)[:, None, None]) / BEV_LOGODDS_SCALE, -1.0, 0.0)
        np.testing.assert_array_equal(norm.astype(np.float32), bev[:3])
