"""Train scenes where the caller stops calling before the window tick (the robot must keep going)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from acousticdiffusion.dataset.episode import simulate_episode
from acousticdiffusion.dataset.shards import make_window, scene_seed, val_plan
from acousticdiffusion.scenes.scene import SceneConfig, sample_scene
from synth_helpers import library, needs_espeak


def test_silent_ending_draws_leave_the_rest_of_the_scene_unchanged() -> None:
    counts = {c: 2 for c in ("caller_female", "caller_male", "speech_female", "speech_male", "noise",
                             "domestic", "laughter", "music", "instrument", "telephone")}
    on, off = SceneConfig(p_caller_silent_end=1.0), SceneConfig(p_caller_silent_end=0.0)
    silent = 0
    for i in range(40):
        a, b = sample_scene(on, counts, 100 + i, i), sample_scene(off, counts, 100 + i, i)
        assert dataclasses.replace(a, caller_silent_s=0.0) == b and b.caller_silent_s == 0.0
        if a.by_role("caller"):
            assert a.caller_silent_s == 0.0 or 1.0 <= a.caller_silent_s <= a.duration_s - 2.5
            silent += a.caller_silent_s > 0
    assert silent > 5
    with pytest.raises(ValueError, match="p_caller_silent_end"):
        SceneConfig(p_caller_silent_end=1.5)


@needs_espeak
def test_a_silent_caller_stops_sounding_and_val_never_has_one(tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "train")
    cfg = dataclasses.replace(cfg, scene=dataclasses.replace(cfg.scene, p_caller_silent_end=1.0))
    counts = {c: lib.count(c) for c in lib.audio}
    sc = next(s for i in range(50) if (s := sample_scene(cfg.scene, counts, scene_seed(1, "train", i), i)).caller_silent_s > 1.5)
    ep = simulate_episode(sc, lib, cfg.sim, cfg.expert, cfg.odas, with_audio=True)
    ci = next(k for k, s in enumerate(sc.sources) if s.role == "caller")
    hop_s = cfg.sim.hop_s
    tail = np.arange(len(ep.stream.timestamp)) * hop_s >= sc.duration_s - sc.caller_silent_s + 2.5  # linger is over
    caller_tracks = [t for t, s in ep.stream.track_source.items() if s == ci]
    assert not np.isin(ep.stream.sst_id[tail], caller_tracks).any()
    # the expert still goes to the caller: the window's target moves
    w = make_window(cfg, lib, 1, "train", sc.index, None)
    assert w["has_caller"] == 1
    # val windows follow the paper's composition with callers calling to the end, whatever the config says
    plan = val_plan(2)
    i = next(k for k, r in enumerate(plan) if r.caller is not None)
    quiet_cfg = dataclasses.replace(cfg, scene=dataclasses.replace(cfg.scene, p_caller_silent_end=0.0))
    a, b = make_window(cfg, lib, 2, "val", i, plan[i]), make_window(quiet_cfg, lib, 2, "val", i, plan[i])
    assert all(np.array_equal(a[k], b[k]) for k in a)
