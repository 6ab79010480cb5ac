"""AST input features in numpy, identical to transformers' ASTFeatureExtractor (its numpy path):
Kaldi-style 128-bin log-mel fbank, 25 ms Hann frames, 10 ms hop, pre-emphasis 0.97, per-frame DC
removal, 1024 frames (zero-padded or cut), normalized with the AudioSet mean/std.

Used by the ONNX runtime, which must not import torch or transformers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from acousticdiffusion.recognizer.canonicalize import CanonicalWindow


@dataclass(frozen=True)
class AstFeatureSpec:
    sample_rate: int = 16000
    num_mel_bins: int = 128
    max_length: int = 1024
    mean: float = -4.2677393
    std: float = 4.5689974


def _kaldi_mel(f: np.ndarray) -> np.ndarray:
    return 1127.0 * np.log(1.0 + f / 700.0)


@lru_cache(maxsize=4)
def kaldi_mel_filters(num_mel_bins: int, sample_rate: int) -> np.ndarray:
    """(257, num_mel_bins) filters triangular in Kaldi mel space, 20 Hz .. Nyquist, unnormalized."""
    mel_freqs = np.linspace(_kaldi_mel(np.array(20.0)), _kaldi_mel(np.array(sample_rate // 2)), num_mel_bins + 2)
    fft_freqs = _kaldi_mel((sample_rate / 512.0) * np.arange(257))
    diff = np.diff(mel_freqs)
    slopes = mel_freqs[None] - fft_freqs[:, None]
    down = -slopes[:, :-2] / diff[:-1]
    up = slopes[:, 2:] / diff[1:]
    return np.maximum(0.0, np.minimum(down, up))


def fbank(waveform: np.ndarray, spec: AstFeatureSpec) -> np.ndarray:
    """(max_length, num_mel_bins) float32 normalized log-mel of a mono 16 kHz waveform."""
    x = np.asarray(waveform, dtype=np.float64).reshape(-1)
    if x.shape[0] < 400:
        x = np.pad(x, (0, 400 - x.shape[0]))
    n = 1 + (x.shape[0] - 400) // 160
    fr = x[np.arange(400)[None] + 160 * np.arange(n)[:, None]]
    fr = fr - fr.mean(axis=1, keepdims=True)
    pre = fr.copy()
    pre[:, 1:] -= 0.97 * fr[:, :-1]
    pre[:, 0] *= 1 - 0.97
    pre *= np.hanning(400)[None]
    spec_c = np.fft.rfft(pre, n=512, axis=1).astype(np.complex64)
    power = np.abs(spec_c).astype(np.float64) ** 2
    mel = np.log(np.maximum(1.192092955078125e-07, power @ kaldi_mel_filters(spec.num_mel_bins, spec.sample_rate)))
    out = np.zeros((spec.max_length, spec.num_mel_bins), dtype=np.float32)
    k = min(n, spec.max_length)
    out[:k] = mel[:k]
    return ((out - spec.mean) / (spec.std * 2)).astype(np.float32)


def window_features(windows: list[CanonicalWindow], spec: AstFeatureSpec) -> np.ndarray:
    """(batch, max_length, bins) features of the real audio of each canonical window (the padding
    is not fed to AST; its feature frames are padded after the audio, as AST was trained)."""
    return np.stack([fbank(w.samples[w.samples.shape[0] - w.valid :], spec) for w in windows])
