"""Evidence accumulation over a track's speech decisions (the gate's hysteresis).

Each decision gives a speech margin ``m_k`` (logit minus threshold logit). The gate reads the leaky
sum ``E_k = leak * E_{k-1} + m_k`` (``E_0 = m_0``), a sequential log-likelihood-ratio test with
forgetting: consistent evidence adds up (the confidence ``sigmoid(E)`` grows with it), one misread
decision of a distractor (a single positive margin after negative ones) is outweighed by the
negative history, and a track that stops being speech loses its positive evidence geometrically
(with ``leak`` = 0.7 and 0.5 s decisions, a margin of +3 decays below a new -1 in two decisions).
Chosen over a two-threshold hysteresis because it needs no second threshold and its delay scales
with how sure the evidence is (a strong first decision opens the gate at once).
"""

from __future__ import annotations

import math
from collections.abc import Iterable


class SpeechEvidence:
    """Per-track leaky evidence; ``update(track_id, margin)`` returns the accumulated margin."""

    def __init__(self, leak: float = 0.7, clip: float = 20.0) -> None:
        if not 0.0 <= leak < 1.0:
            raise ValueError(f"SpeechEvidence.leak = {leak}: must be in [0, 1)")
        if clip <= 0:
            raise ValueError(f"SpeechEvidence.clip = {clip}: must be > 0")
        self.leak = leak
        self.clip = clip
        self._e: dict[int, float] = {}

    def update(self, track_id: int, margin: float) -> float:
        if not math.isfinite(margin):
            raise ValueError(f"speech margin of track {track_id} is not finite: {margin}")
        prev = self._e.get(track_id)
        e = float(margin) if prev is None else self.leak * prev + float(margin)
        e = max(-self.clip, min(self.clip, e))
        self._e[track_id] = e
        return e

    def get(self, track_id: int) -> float | None:
        return self._e.get(track_id)

    def forget(self, keep: Iterable[int]) -> None:
        k = set(keep)
        for tid in [t for t in self._e if t not in k]:
            del self._e[tid]


class LeakyMean:
    """Per-track mean with forgetting, ``(sum leak^j x_{k-j}) / (sum leak^j)``: the distress logit
    of a track averaged over its recent decisions, so one window's swing (a young track's estimate
    from half a second of audio) does not flip which speaker is preferred."""

    def __init__(self, leak: float = 0.7) -> None:
        if not 0.0 <= leak < 1.0:
            raise ValueError(f"LeakyMean.leak = {leak}: must be in [0, 1)")
        self.leak = leak
        self._s: dict[int, tuple[float, float]] = {}

    def update(self, track_id: int, x: float) -> float:
        if not math.isfinite(x):
            raise ValueError(f"value of track {track_id} is not finite: {x}")
        s, w = self._s.get(track_id, (0.0, 0.0))
        s, w = self.leak * s + float(x), self.leak * w + 1.0
        self._s[track_id] = (s, w)
        return s / w

    def forget(self, keep: Iterable[int]) -> None:
        k = set(keep)
        for tid in [t for t in self._s if t not in k]:
            del self._s[tid]


def confidence(evidence: float) -> float:
    """Probability that the track is speech given the accumulated evidence."""
    return 0.5 * (1.0 + math.tanh(0.5 * evidence))
