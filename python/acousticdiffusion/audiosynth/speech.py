"""espeak-ng speech for the synthesized labelled set: distress calls vs calm reading.

Distress: short calls for help, raised pitch (espeak ``-p`` 72-95), faster (150-185 wpm), loud
(``-a`` 170-200). Calm: ordinary sentences, ``-p`` 30-55, 135-170 wpm, ``-a`` 90-130. Both classes use
male and female voices, so that the probe cannot learn sex for distress. Phrase lists and espeak
voice variants are split in a fit half and a held-out half (held-out voices are never fitted on).
"""

from __future__ import annotations

import io
import shutil
import subprocess
import wave
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.resampling import resample

VOICES = {
    "fit": ("en-us+f3", "en+f2", "en+f4", "en-us+m3", "en+m1", "en+m3"),
    "heldout": ("en+f1", "en-us+f5", "en-gb-scotland+m2", "en+m7", "en-us+linda", "en+adam"),
}

DISTRESS_PHRASES = {
    "fit": (
        "help me", "help, I am here", "somebody help", "please help me", "help, over here",
        "I am trapped, help", "can anyone hear me", "help, I can't move", "get me out of here",
        "please, somebody, help", "I'm stuck, help me", "help! help!", "is anyone there, help",
        "I'm hurt, please come", "over here, help me",
    ),
    "heldout": (
        "I am here, help", "help!", "please hurry, help", "I need help", "someone help me please",
        "help, I am under here", "please find me", "help us", "I'm injured, help",
    ),
}
CALM_PHRASES = {
    "fit": (
        "The weather today is mild with a light breeze from the west.",
        "I think we should buy some bread and milk on the way home.",
        "The meeting has been moved to Thursday afternoon.",
        "She said the train would arrive a few minutes late.",
        "We planted tomatoes and beans in the garden last spring.",
        "The library opens at nine and closes at six on weekdays.",
        "My brother is reading a long book about the history of ships.",
        "Please remember to water the plants while I am away.",
        "The new bridge will open to traffic next month.",
        "He usually walks the dog before breakfast.",
        "There is a small cafe at the corner of the street.",
        "The report covers sales figures for the last quarter.",
    ),
    "heldout": (
        "Our neighbours are painting their fence a light blue colour.",
        "The museum has a new exhibition about ancient maps.",
        "I will call you when the package arrives tomorrow.",
        "The children played football in the park after school.",
        "We talked about the plans for the summer holiday.",
        "The soup needs a little more salt and pepper.",
    ),
}


@dataclass(frozen=True)
class Utterance:
    text: str
    voice: str
    pitch: int
    speed: int
    amplitude: int
    distress: bool


def espeak_available() -> bool:
    return shutil.which("espeak-ng") is not None


def speak(u: Utterance, sample_rate: int = 16000) -> np.ndarray:
    """Render one utterance with espeak-ng (22.05 kHz) and resample to ``sample_rate``."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise RuntimeError("espeak-ng is not installed (apt-get install espeak-ng); needed for synthesized speech")
    cmd = [exe, "-v", u.voice, "-p", str(u.pitch), "-s", str(u.speed), "-a", str(u.amplitude), "--stdout", u.text]
    wav = subprocess.run(cmd, check=True, capture_output=True).stdout
    with wave.open(io.BytesIO(wav)) as w:
        rate = w.getframerate()
        x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(np.float64) / 32768.0
    x = resample(x, rate, sample_rate)
    nz = np.nonzero(np.abs(x) > 1e-3)[0]
    return x[nz[0] : nz[-1] + 1] if nz.size else x


def draw_utterance(rng: np.random.Generator, distress: bool, split: str) -> Utterance:
    if split not in DISTRESS_PHRASES:
        raise ValueError(f"split must be one of {sorted(DISTRESS_PHRASES)}, got {split!r}")
    voice = str(rng.choice(VOICES[split]))
    if distress:
        return Utterance(str(rng.choice(DISTRESS_PHRASES[split])), voice, int(rng.integers(72, 96)),
                         int(rng.integers(150, 186)), int(rng.integers(170, 201)), True)
    return Utterance(str(rng.choice(CALM_PHRASES[split])), voice, int(rng.integers(30, 56)),
                     int(rng.integers(135, 171)), int(rng.integers(90, 131)), False)


def effort_tilt(x: np.ndarray, amount: float, sample_rate: int = 16000) -> np.ndarray:
    """Spectral tilt of ``amount * 6`` dB per octave around 1 kHz (positive boosts the highs,
    negative cuts them), keeping the level. Used label-independently as channel variation."""
    spec = np.fft.rfft(x)
    f = np.maximum(np.fft.rfftfreq(x.size, 1.0 / sample_rate), 100.0)
    y = np.fft.irfft(spec * (f / 1000.0) ** amount, n=x.size)
    return y * (np.sqrt(np.mean(x * x)) / max(np.sqrt(np.mean(y * y)), 1e-12))
