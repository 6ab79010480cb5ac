"""Band-limited resampling (soxr), shared by the recognizer's canonical windows and audio synthesis."""

from __future__ import annotations

import numpy as np
import soxr


def resample(audio: np.ndarray, from_rate: int, to_rate: int) -> np.ndarray:
    """Band-limited resampling with soxr (HQ); a no-op when the rates match."""
    if from_rate <= 0:
        raise ValueError(f"sample rate must be > 0, got {from_rate}")
    if from_rate == to_rate or audio.size == 0:
        return audio
    return soxr.resample(np.ascontiguousarray(audio, dtype=np.float64), from_rate, to_rate, quality="HQ")
