"""fit-recognizer CLI and the local corpus loaders."""

from __future__ import annotations

import argparse
import wave
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.audiosynth import corpora
from acousticdiffusion.recognizer import RecognizerCheckpoint, load_recognizer
from acousticdiffusion.recognizer.fit import cli as fit_cli
from acousticdiffusion.audiosynth.labelled import SynthSpec, synthesize
from acousticdiffusion.audiosynth.speech import espeak_available


def _write_wav(path: Path, x: np.ndarray, rate: int = 16000) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes((np.clip(x, -1, 1) * 32767).astype("<i2").tobytes())


def test_ravdess_and_esc50_loaders(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    r = tmp_path / "ravdess" / "Actor_01"
    _write_wav(r / "03-01-06-01-01-01-01.wav", rng.standard_normal(8000) * 0.1, 48000)  # fearful
    _write_wav(r / "03-01-01-01-01-01-01.wav", rng.standard_normal(8000) * 0.1, 48000)  # neutral
    _write_wav(r / "03-02-06-01-01-01-01.wav", rng.standard_normal(8000) * 0.1, 48000)  # song: skipped
    clips = corpora.load_ravdess(tmp_path / "ravdess")
    assert [(c.label, c.distress, c.speech, c.sample_rate) for c in clips] == [
        ("calm", False, True, 48000), ("distress", True, True, 48000)]
    e = tmp_path / "esc50"
    _write_wav(e / "audio" / "1-100-A-0.wav", rng.standard_normal(4000) * 0.1)
    (e / "meta").mkdir()
    (e / "meta" / "esc50.csv").write_text("filename,fold,target,category\n1-100-A-0.wav,1,0,dog\n")
    esc = corpora.load_esc50(e)
    assert len(esc) == 1 and esc[0].label == "dog" and not esc[0].speech
    with pytest.raises(FileNotFoundError, match="RAVDESS"):
        corpora.load_ravdess(tmp_path / "nothing")
    with pytest.raises(FileNotFoundError, match="LibriSpeech"):
        corpora.load_librispeech(tmp_path)


def test_librispeech_flac_loader(tmp_path: Path) -> None:
    soundfile = pytest.importorskip("soundfile")
    x = np.random.default_rng(1).standard_normal(16000) * 0.1
    f = tmp_path / "libri" / "19" / "198" / "19-198-0001.flac"
    f.parent.mkdir(parents=True)
    soundfile.write(str(f), x, 16000)
    clips = corpora.load_librispeech(tmp_path / "libri")
    assert len(clips) == 1 and clips[0].label == "calm" and clips[0].speech and not clips[0].distress
    assert np.allclose(clips[0].audio, x, atol=1e-4)


@pytest.mark.skipif(not espeak_available(), reason="espeak-ng not installed")
def test_fit_recognizer_cli_writes_a_loadable_checkpoint(tmp_path: Path) -> None:
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    args = p.parse_args(["--out", str(tmp_path / "ck"), "--distress", "6", "--calm", "6", "--per-nonspeech", "2",
                         "--seed", "3"])
    assert fit_cli.run(args) == 0
    ck = RecognizerCheckpoint.load(tmp_path / "ck", backend="embedded")
    assert ck.fit_report["n_clips"] == 24 and ck.fit_report["sources"] == ["synth"]
    rec = load_recognizer(tmp_path / "ck")
    clips = synthesize(SynthSpec(distress=2, calm=2, per_nonspeech=1, seed=9, split="heldout"))
    out = rec.recognize_audio([c.audio for c in clips], 16000)
    assert sum(r.is_speech == c.speech for r, c in zip(out, clips)) >= len(clips) - 2


def test_synthesized_set_is_deterministic_and_labelled() -> None:
    if not espeak_available():
        pytest.skip("espeak-ng not installed")
    a = synthesize(SynthSpec(distress=1, calm=1, per_nonspeech=1, seed=4))
    b = synthesize(SynthSpec(distress=1, calm=1, per_nonspeech=1, seed=4))
    assert [c.label for c in a] == ["distress", "calm", "telephone", "music", "instrument", "laughter",
                                    "domestic", "noise"]
    assert all(np.array_equal(x.audio, y.audio) for x, y in zip(a, b))
    assert all(3 * 16000 <= c.audio.size <= 163840 for c in a)
    with pytest.raises(ValueError, match="split"):
        SynthSpec(split="test")
