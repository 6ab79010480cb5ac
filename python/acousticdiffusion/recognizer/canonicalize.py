"""Canonical audio windows, shared by fitting and the runtime (DESIGN.md §5).

downmix -> resample (soxr) -> remove DC -> keep the trailing window (pad in front) -> RMS-normalize.
The window length, sample rate and levels come from a :class:`WindowSpec`, which is read from the
recognizer checkpoint, so offline and online preprocessing cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acousticdiffusion.resampling import resample


@dataclass(frozen=True)
class WindowSpec:
    """Shape and level of a canonical window (stored in the recognizer checkpoint)."""

    sample_rate: int = 16000
    window_samples: int = 163840  # 10.24 s at 16 kHz (paper)
    target_rms: float = 0.05  # about -26 dBFS
    silence_rms: float = 1e-5  # below this the window is treated as silence and not amplified

    def __post_init__(self) -> None:
        if self.sample_rate <= 0:
            raise ValueError(f"WindowSpec.sample_rate must be > 0, got {self.sample_rate}")
        if self.window_samples <= 0:
            raise ValueError(f"WindowSpec.window_samples must be > 0, got {self.window_samples}")
        if not 0.0 < self.target_rms < 1.0:
            raise ValueError(f"WindowSpec.target_rms must be in (0, 1), got {self.target_rms}")
        if not 0.0 < self.silence_rms < self.target_rms:
            raise ValueError(
                f"WindowSpec.silence_rms must be in (0, target_rms={self.target_rms}), got {self.silence_rms}"
            )

    @property
    def window_s(self) -> float:
        return self.window_samples / self.sample_rate


@dataclass(frozen=True)
class CanonicalWindow:
    """A canonical window: ``samples`` has exactly ``window_samples`` values; the real audio is the
    last ``valid`` of them (the front is zero padding)."""

    samples: np.ndarray  # float32, shape (window_samples,)
    valid: int
    input_rms: float  # RMS of the real audio after DC removal, before normalization
    silent: bool

    @property
    def valid_mask(self) -> np.ndarray:
        mask = np.zeros(self.samples.shape[0], dtype=bool)
        if self.valid:
            mask[-self.valid :] = True
        return mask


def to_float_audio(audio: np.ndarray) -> np.ndarray:
    """Integer PCM is scaled to [-1, 1]; float audio is returned as float64."""
    a = np.asarray(audio)
    if a.dtype.kind == "i":
        return a.astype(np.float64) / float(-np.iinfo(a.dtype).min)
    if a.dtype.kind == "u":
        info = np.iinfo(a.dtype)
        mid = (int(info.max) + 1) / 2.0
        return (a.astype(np.float64) - mid) / mid
    if a.dtype.kind != "f":
        raise TypeError(f"audio must be integer or float PCM, got dtype {a.dtype}")
    return a.astype(np.float64)


def downmix(audio: np.ndarray) -> np.ndarray:
    """Mean over channels. Accepts (n,) or channels-last (n, channels)."""
    a = np.asarray(audio)
    if a.ndim == 1:
        return a
    if a.ndim == 2:
        return a.mean(axis=1)
    raise ValueError(f"audio must have shape (n,) or (n, channels), got {a.shape}")


def canonicalize(audio: np.ndarray, sample_rate: int, spec: WindowSpec) -> CanonicalWindow:
    """Turn any PCM clip into the recognizer's canonical window.

    Longer clips keep their trailing ``spec.window_samples``; shorter ones are zero-padded in front,
    and ``valid`` says how much real audio there is. RMS normalization uses only the real audio and
    never amplifies silence (no division by zero); the gain is capped so that no sample exceeds 1.
    """
    mono = resample(downmix(to_float_audio(audio)), int(sample_rate), spec.sample_rate)
    n = spec.window_samples
    real = mono[-n:] if mono.shape[0] > n else mono
    valid = int(real.shape[0])
    out = np.zeros(n, dtype=np.float32)
    if valid == 0:
        return CanonicalWindow(out, 0, 0.0, True)
    real = real - real.mean()
    rms = float(np.sqrt(np.mean(real * real)))
    if not np.isfinite(rms):
        raise ValueError("audio contains NaN or infinite samples")
    if rms < spec.silence_rms:
        out[n - valid :] = real.astype(np.float32)
        return CanonicalWindow(out, valid, rms, True)
    peak = float(np.max(np.abs(real)))
    gain = min(spec.target_rms / rms, 1.0 / peak)
    out[n - valid :] = (real * gain).astype(np.float32)
    return CanonicalWindow(out, valid, rms, False)
