"""The source-audio library: local corpora map onto the scene classes; clips and activity are sane."""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np
import pytest
from synth_helpers import library, needs_espeak

from acousticdiffusion.scenes import library as lib_mod
from acousticdiffusion.scenes.library import CLASSES, LibraryConfig, hop_activity


def _wav(path: Path, seconds: float, freq: float, rate: int = 22050) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.arange(int(seconds * rate)) / rate
    x = (0.3 * np.sin(2 * np.pi * freq * t) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(x.tobytes())


def test_local_corpora_map_onto_scene_classes(tmp_path: Path) -> None:
    rav = tmp_path / "RAVDESS"
    for actor in (1, 2, 3, 4):
        for take in (1, 2):
            _wav(rav / f"Actor_{actor:02d}" / f"03-01-06-01-01-{take:02d}-{actor:02d}.wav", 1.0, 300 + actor)  # fearful
            _wav(rav / f"Actor_{actor:02d}" / f"03-01-01-01-01-{take:02d}-{actor:02d}.wav", 1.0, 200)  # neutral: unused
    esc = tmp_path / "ESC-50"
    (esc / "meta").mkdir(parents=True)
    rows = ["filename,fold,target,category,esc10,src_file,take"]
    for i, cat in enumerate(["laughing", "laughing", "vacuum_cleaner", "vacuum_cleaner", "dog", "dog"]):
        _wav(esc / "audio" / f"{i}.wav", 5.0, 500 + i, rate=44100)
        rows.append(f"{i}.wav,1,0,{cat},False,x,A")
    (esc / "meta" / "esc50.csv").write_text("\n".join(rows) + "\n")
    cfg = LibraryConfig(clips_per_class=2, ravdess=str(rav), esc50=str(esc))
    train = lib_mod._corpus_clips(cfg, "train")
    val = lib_mod._corpus_clips(cfg, "val")
    assert set(train) == {"caller_male", "caller_female", "laughter", "domestic"}  # dogs are not a paper class
    assert len(train["caller_male"]) == 2 and len(train["caller_female"]) == 2  # odd actors male, even female; fearful only
    assert len(train["laughter"]) == 1 and len(val["laughter"]) == 1  # disjoint halves for train and val
    for clips in train.values():
        for x in clips:
            assert x.ndim == 1 and abs(x.size - round(x.size / 16000) * 16000) < 200  # resampled to 16 kHz
    clip = lib_mod._assemble(train["caller_male"], 163840, np.random.default_rng(0))
    assert clip.shape == (163840,)


def test_hop_activity_follows_the_sound() -> None:
    x = np.zeros(16000 * 4)
    x[16000:32000] = np.sin(np.arange(16000) * 0.1)
    act = hop_activity(x)
    assert act.shape == (500,)
    assert act[140:240].all() and not act[:100].any() and not act[280:].any()


@needs_espeak
def test_cached_library_is_complete_and_roles_are_as_designed(tmp_path_factory: pytest.TempPathFactory) -> None:
    _cfg, lib = library(tmp_path_factory)
    import math

    thr = math.log(lib.speech_threshold / (1 - lib.speech_threshold))
    for cls in CLASSES:
        assert lib.audio[cls].shape == (2, 163840) and lib.activity[cls].shape == (2, 1280)
        assert len(lib.recognition[cls]) == 2
        speech = [r.speech_logit >= thr for r in lib.recognition[cls]]
        if cls.startswith(("caller", "speech")):
            assert all(speech), cls  # every voice clip is ATTRACT
        else:
            assert not any(speech), cls  # no distractor is
    calm = max(r.distress_prob for c in ("speech_female", "speech_male") for r in lib.recognition[c])
    callers = min(r.distress_prob for c in ("caller_female", "caller_male") for r in lib.recognition[c])
    assert callers > calm  # the caller is preferred over a calm speaker


def test_the_cache_folder_is_keyed_by_the_recognizer_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A library stores recognitions: another recognizer checkpoint must not reuse it; a byte-identical
    copy of the same checkpoint may."""
    import shutil

    from acousticdiffusion.recognizer.interface import CHECKPOINT_ENV, default_checkpoint_dir

    cfg = LibraryConfig(cache_dir=str(tmp_path / "cache"))
    monkeypatch.delenv(CHECKPOINT_ENV, raising=False)
    shipped = lib_mod.cache_folder(cfg, "val")
    assert shipped.parent == tmp_path / "cache" and shipped.name.startswith("val-")
    assert lib_mod.cache_folder(cfg, "train") != shipped
    same = tmp_path / "same"
    shutil.copytree(default_checkpoint_dir(), same)
    monkeypatch.setenv(CHECKPOINT_ENV, str(same))
    assert lib_mod.cache_folder(cfg, "val") == shipped
    meta = same / "meta.json"
    meta.write_text(meta.read_text() + "\n")
    assert lib_mod.cache_folder(cfg, "val") != shipped  # one byte differs: another library
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no files to fingerprint"):
        lib_mod.recognizer_fingerprint(empty)
