"""The locally synthesized labelled set: windows of distress calls, calm reading and non-speech.

Each clip imitates a track's trailing window: 3-10.24 s of audio (a young track is shorter), speech
as several utterances with pauses, plus a noise floor, often a weaker distractor, and often a
room-like reverb and a random channel colouring; half of the speech clips carry a second talker (either class) 1-12 dB below
the labelled one, as ODAS's separated tracks do. ``split="fit"`` and ``split="heldout"`` use disjoint phrase lists and should use
different seeds, so a held-out set is never seen by fitting.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.audiosynth.sounds import GENERATORS, noise
from acousticdiffusion.audiosynth.speech import draw_utterance, effort_tilt, speak

log = logging.getLogger(__name__)

SPEECH_CLASSES = ("distress", "calm")
NONSPEECH_CLASSES = tuple(GENERATORS)


@dataclass(frozen=True)
class Clip:
    audio: np.ndarray  # float32 mono at ``sample_rate``
    sample_rate: int
    label: str  # one of SPEECH_CLASSES + NONSPEECH_CLASSES (or a corpus label)
    speech: bool
    distress: bool


@dataclass(frozen=True)
class SynthSpec:
    distress: int = 40
    calm: int = 40
    per_nonspeech: int = 10  # per non-speech class
    seed: int = 0
    split: str = "fit"
    window_s: float = 10.24
    sample_rate: int = 16000

    def __post_init__(self) -> None:
        for name in ("distress", "calm", "per_nonspeech"):
            if getattr(self, name) < 0:
                raise ValueError(f"SynthSpec.{name} must be >= 0, got {getattr(self, name)}")
        if self.split not in ("fit", "heldout"):
            raise ValueError(f"SynthSpec.split must be 'fit' or 'heldout', got {self.split!r}")


def _reverb(rng: np.random.Generator, x: np.ndarray, sr: int) -> np.ndarray:
    rt60 = float(rng.uniform(0.2, 0.6))
    n = int(0.3 * sr)
    t = np.arange(n) / sr
    tail = rng.standard_normal(n) * np.exp(-6.91 * t / rt60)
    tail[: int(0.003 * sr)] = 0.0
    drr_db = float(rng.uniform(3.0, 12.0))
    tail *= 10 ** (-drr_db / 20.0) / max(np.sqrt(np.sum(tail**2)), 1e-12)
    ir = tail
    ir[0] = 1.0
    m = x.size + n - 1
    k = 1 << (m - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(x, k) * np.fft.rfft(ir, k), k)[: x.size]


def _channel(rng: np.random.Generator, x: np.ndarray, sr: int) -> np.ndarray:
    """Random microphone/beamformer colouring, independent of the label: a tilt and a low-pass."""
    if rng.random() < 0.5:
        x = effort_tilt(x, float(rng.uniform(-0.8, 0.8)), sr)
    if rng.random() < 0.5:
        spec = np.fft.rfft(x)
        f = np.fft.rfftfreq(x.size, 1.0 / sr)
        cut = float(rng.uniform(3000.0, 7000.0))
        spec *= 1.0 / np.sqrt(1.0 + (f / cut) ** 8)
        x = np.fft.irfft(spec, n=x.size)
    return x


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def _speech_track(rng: np.random.Generator, n: int, sr: int, distress: bool, split: str) -> np.ndarray:
    out = np.zeros(n)
    pos = int(rng.uniform(0.0, 0.8) * sr)
    while pos < n:
        u = draw_utterance(rng, distress, split)
        x = speak(u, sr)
        seg = min(x.size, n - pos)
        out[pos : pos + seg] = x[:seg]
        pos += seg + int(rng.uniform(0.2, 1.2) * sr)
    return out


def make_clip(rng: np.random.Generator, label: str, spec: SynthSpec) -> Clip:
    sr = spec.sample_rate
    full = int(round(spec.window_s * sr))
    n = full if rng.random() < 0.35 else int(rng.uniform(3.0, spec.window_s) * sr)
    speech = label in SPEECH_CLASSES
    if speech:
        x = _speech_track(rng, n, sr, label == "distress", spec.split)
    elif label in GENERATORS:
        x = GENERATORS[label](rng, n, sr)
    else:
        raise ValueError(f"unknown synthesized class {label!r}; known: {SPEECH_CLASSES + NONSPEECH_CLASSES}")
    level = _rms(x[np.abs(x) > 1e-4]) if np.any(np.abs(x) > 1e-4) else 1.0
    if speech and rng.random() < 0.5:  # a second talker leaking in, as ODAS separation leaves it
        other = _speech_track(rng, n, sr, bool(rng.random() < 0.5), spec.split)
        rel_db = float(rng.uniform(-12.0, -1.0))
        active = other[np.abs(other) > 1e-4]
        x = x + other * level / max(_rms(active), 1e-12) * 10 ** (rel_db / 20.0)
    if rng.random() < 0.25:  # a weaker non-speech distractor leaking into the track
        other = str(rng.choice([g for g in GENERATORS if g != label]))
        d = GENERATORS[other](rng, n, sr)
        snr = float(rng.uniform(12.0, 25.0))
        x = x + d * level / max(_rms(d), 1e-12) * 10 ** (-snr / 20.0)
    if rng.random() < 0.6:
        x = _reverb(rng, x, sr)
    x = _channel(rng, x, sr)
    floor_snr = float(rng.uniform(20.0, 45.0))
    x = x + noise(rng, n, sr) * level * 10 ** (-floor_snr / 20.0)
    gain = 10 ** (float(rng.uniform(-30.0, -10.0)) / 20.0) / max(_rms(x), 1e-12)
    return Clip((x * gain).astype(np.float32), sr, label, speech, label == "distress")


def synthesize(spec: SynthSpec, progress: bool = False) -> list[Clip]:
    """Render the labelled set (deterministic for a given spec)."""
    labels = (["distress"] * spec.distress + ["calm"] * spec.calm
              + [c for c in NONSPEECH_CLASSES for _ in range(spec.per_nonspeech)])
    rng = np.random.default_rng(spec.seed)
    seeds = rng.integers(0, 2**63 - 1, size=len(labels))
    it = zip(labels, seeds)
    if progress:
        from tqdm import tqdm

        it = tqdm(list(it), desc=f"synthesizing {spec.split} clips", unit="clip")
    clips = [make_clip(np.random.default_rng(int(s)), lab, spec) for lab, s in it]
    log.info("synthesized %d clips (split %s, seed %d)", len(clips), spec.split, spec.seed)
    return clips
