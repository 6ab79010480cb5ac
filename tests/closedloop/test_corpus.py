"""The emulated corpus: the closed-loop world's separated tracks written in the real-ODAS corpus format."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion import cli
from acousticdiffusion.closedloop.corpus import (FORMAT, RECIPES, EmulatedCorpusSpec, build_emulated_corpus, scene_motion,
                                                 simulate_scene)
from acousticdiffusion.closedloop.world import make_scene
from acousticdiffusion.recognizer.fit.corpus_tracks import HOP, corpus_tracks
from acousticdiffusion.closedloop.corpus import scene_seed
from synth_helpers import library, needs_espeak

SPEC = EmulatedCorpusSpec(scenes=3, seed=4, duration_s=4.0)


def _source_signal(lib, src, hops: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The world's signal of a scene source at the given hop indices (int16 scale)."""
    clip = lib.audio[src.cls][src.clip]
    idx = ((src.offset_hops + hops[:, None]) * HOP + np.arange(HOP)[None, :]) % clip.shape[0]
    return clip[idx.reshape(-1)].astype(np.float64) * src.level * 32768.0


@needs_espeak
def test_written_tracks_are_the_worlds_separated_audio_with_true_labels(tmp_path: Path, tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "train")
    man = build_emulated_corpus(tmp_path / "emu", SPEC, cfg, lib, progress=False)
    assert man["format"] == FORMAT and man["totals"]["scenes"] == 3 and man["totals"]["fit"] == 3
    tracks = corpus_tracks(tmp_path / "emu", "fit")
    assert tracks and not corpus_tracks(tmp_path / "emu", "val")
    checked = 0
    for i in range(SPEC.scenes):
        scene = make_scene(cfg, lib, scene_seed(i, SPEC), *RECIPES[i % len(RECIPES)])
        truth = json.loads((tmp_path / "emu" / "scenes" / f"{i:04d}" / "truth.json").read_text())
        assert [s["cls"] for s in truth["sources"]] == [s.cls for s in scene.sources]
        by_name = {s["name"]: k for k, s in enumerate(truth["sources"])}
        for tr in (t for t in tracks if t.scene == f"{i:04d}"):
            if tr.cls == "phantom" or tr.duplicate:
                continue
            src = scene.sources[by_name[truth["tracks"][str(tr.track_id)]["source"]]]
            assert tr.cls == src.cls and tr.role == src.role
            hops = np.round(tr.hop_t * 16000 / HOP).astype(int) - 1
            sig = _source_signal(lib, src, hops)
            resid = tr.audio.astype(np.float64) - sig
            # what is left is the other sources' -30 dB leakage, the DC offset and rounding: far below the source
            rms = lambda x: math.sqrt(float(np.mean(x**2)) + 1e-12)  # noqa: E731
            assert rms(resid) < 0.2 * rms(sig) + 20.0, (tr.scene, tr.track_id, tr.cls)
            lv = truth["sources"][by_name[truth["tracks"][str(tr.track_id)]["source"]]]["level_db"]
            assert lv == pytest.approx(20 * math.log10(rms(lib.audio[src.cls][src.clip].astype(np.float64) * src.level)), abs=0.06)
            checked += 1
    assert checked >= 3


@needs_espeak
def test_scenes_are_deterministic_and_the_build_resumes(tmp_path: Path, tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    cfg, lib = library(tmp_path_factory, "train")
    a = simulate_scene(1, SPEC, cfg, lib)
    b = simulate_scene(1, SPEC, cfg, lib)
    assert a[0] == b[0] and a[2] == b[2] and np.array_equal(a[3], b[3])
    assert a[3].shape == (int(round(SPEC.duration_s / cfg.sim.hop_s)) * HOP, cfg.sim.slots)
    root = tmp_path / "emu"
    small = EmulatedCorpusSpec(scenes=2, seed=4, duration_s=4.0)
    build_emulated_corpus(root, small, cfg, lib, progress=False)
    first = (root / "scenes" / "0000" / "separated.flac").stat().st_mtime_ns
    (root / "scenes" / ".0002-left-by-a-crash").mkdir()  # an interrupted write is not a scene
    man = build_emulated_corpus(root, SPEC, cfg, lib, progress=False)  # resumes: only scene 2 is new
    assert (root / "scenes" / "0000" / "separated.flac").stat().st_mtime_ns == first
    assert [e["id"] for e in man["scenes"]] == ["0000", "0001", "0002"]
    with pytest.raises(ValueError, match="seed = 4, asked for 5"):
        build_emulated_corpus(root, EmulatedCorpusSpec(scenes=2, seed=5, duration_s=4.0), cfg, lib, progress=False)
    with pytest.raises(ValueError, match="plays the 'val' library"):
        simulate_scene(0, EmulatedCorpusSpec(split="val"), cfg, lib)


def test_motions_follow_the_cycle_and_bad_specs_are_named() -> None:
    kinds = [scene_motion(i, SPEC) for i in range(8)]
    assert [m.kind for m in kinds] == ["still", "still", "turn", "drive"] * 2
    assert all(m.v == 0 and m.w == 0 for m in kinds if m.kind == "still")
    assert all(m.v == 0 and 0.15 <= abs(m.w) <= 0.5 for m in kinds if m.kind == "turn")
    assert all(0.1 <= m.v <= 0.3 for m in kinds if m.kind == "drive")
    assert scene_seed(0, SPEC) != scene_seed(1, SPEC) != scene_seed(1, EmulatedCorpusSpec(seed=5))
    with pytest.raises(ValueError, match="scenes = 0"):
        EmulatedCorpusSpec(scenes=0)
    with pytest.raises(ValueError, match="duration_s = 1.0"):
        EmulatedCorpusSpec(duration_s=1.0)
    with pytest.raises(ValueError, match="split = 'test'"):
        EmulatedCorpusSpec(split="test")


def test_command_refuses_a_folder_of_another_corpus(tmp_path: Path, caplog) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "acousticdiffusion-odas-corpus/1"}))
    assert cli.main(["emulated-corpus", "--out", str(tmp_path), "--scenes", "1", "--no-progress"]) == 2
    assert "not an emulated corpus" in caplog.text
    assert cli.main(["emulated-corpus", "--out", str(tmp_path / "x"), "--scenes", "0"]) == 2
    assert "scenes = 0" in caplog.text
