"""Loaders for local labelled corpora (nothing is downloaded): RAVDESS, LibriSpeech, ESC-50.

* RAVDESS (speech actors, ``Actor_*/03-01-EE-...wav``): emotion code 06 (fearful) is distress, the
  other emotions are calm speech. Song files (modality 03-02) are skipped.
* LibriSpeech (``*/*/*.flac``): calm read speech.
* ESC-50 (``audio/*.wav`` + ``meta/esc50.csv``): environmental sounds, all non-speech; the category
  becomes the label.
FLAC needs the ``soundfile`` package (the ``train`` extra); WAV is read with the standard library.
"""

from __future__ import annotations

import csv
import logging
import wave
from pathlib import Path

import numpy as np

from acousticdiffusion.audiosynth.labelled import Clip

log = logging.getLogger(__name__)
RAVDESS_FEARFUL = "06"


def read_audio(path: Path) -> tuple[np.ndarray, int]:
    """Mono-or-multichannel float audio (frames, channels) and its sample rate."""
    if path.suffix.lower() == ".wav":
        try:
            with wave.open(str(path)) as w:
                width, ch, rate = w.getsampwidth(), w.getnchannels(), w.getframerate()
                raw = w.readframes(w.getnframes())
            if width == 2:
                x = np.frombuffer(raw, "<i2").astype(np.float32) / 32768.0
                return x.reshape(-1, ch), rate
        except wave.Error:
            pass
    try:
        import soundfile
    except ImportError as e:
        raise RuntimeError(f"reading {path} needs the soundfile package (pip install soundfile)") from e
    x, rate = soundfile.read(str(path), dtype="float32", always_2d=True)
    return x, int(rate)


def _clip(path: Path, label: str, speech: bool, distress: bool) -> Clip:
    x, rate = read_audio(path)
    return Clip(x.mean(axis=1).astype(np.float32), rate, label, speech, distress)


def load_ravdess(root: Path, limit: int | None = None) -> list[Clip]:
    files = sorted(p for p in root.rglob("*.wav") if p.name.split("-")[:2] == ["03", "01"])
    if not files:
        raise FileNotFoundError(f"no RAVDESS speech files (03-01-*.wav) under {root}")
    out = []
    for p in files[:limit]:
        fearful = p.name.split("-")[2] == RAVDESS_FEARFUL
        out.append(_clip(p, "distress" if fearful else "calm", True, fearful))
    return out


def load_librispeech(root: Path, limit: int | None = None) -> list[Clip]:
    files = sorted(root.rglob("*.flac"))
    if not files:
        raise FileNotFoundError(f"no LibriSpeech .flac files under {root}")
    return [_clip(p, "calm", True, False) for p in files[:limit]]


def load_esc50(root: Path, limit: int | None = None) -> list[Clip]:
    meta = root / "meta" / "esc50.csv"
    if not meta.is_file():
        raise FileNotFoundError(f"ESC-50 metadata not found at {meta}")
    with meta.open(newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for row in rows[:limit]:
        out.append(_clip(root / "audio" / row["filename"], row["category"], False, False))
    return out
