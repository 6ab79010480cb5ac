"""Weight-free features of the embedded backend, in numpy: Silero frame pooling and a 128-d latent.

The latent is log-mel statistics plus prosody, pooled over the window's real audio and weighted
toward frames the VAD calls speech:

* 56 weighted means and 56 weighted standard deviations of a 56-band log-mel spectrogram
  (25 ms Hann frames, 10 ms hop, 60-7600 Hz), with the window's mean log energy removed from the
  means (so the level does not leak in);
* 16 prosody and texture statistics: log-F0 median, 10th and 90th percentile, spread and slope
  (autocorrelation pitch over voiced frames), voiced fraction, mean |delta log-mel|, spectral
  centroid mean and spread, spectral flatness, log-energy spread, high/low band ratio, energy
  modulation at 2-8 Hz, VAD speech fraction, VAD mean, and the real-audio fraction of the window.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SR = 16000
N_FFT = 512
WIN = 400
HOP = 160
N_MELS = 56
F_MIN = 60.0
F_MAX = 7600.0
LATENT_DIM = 128
SPEECH_FEATURES = ("top_logit_mean", "mean_logit", "speech_fraction")
_LOGIT_CLIP = 8.0


@lru_cache(maxsize=4)
def mel_filters(n_mels: int = N_MELS, n_fft: int = N_FFT, sr: int = SR) -> np.ndarray:
    """HTK-mel triangular filters, (n_fft // 2 + 1, n_mels), area-normalized."""
    def hz2mel(f: np.ndarray) -> np.ndarray:
        return 2595.0 * np.log10(1.0 + f / 700.0)

    def mel2hz(m: np.ndarray) -> np.ndarray:
        return 700.0 * (10.0 ** (m / 2595.0) - 1.0)

    edges = mel2hz(np.linspace(hz2mel(np.array(F_MIN)), hz2mel(np.array(F_MAX)), n_mels + 2))
    freqs = np.linspace(0.0, sr / 2.0, n_fft // 2 + 1)
    lo, mid, hi = edges[:-2], edges[1:-1], edges[2:]
    up = (freqs[:, None] - lo[None]) / (mid - lo)[None]
    down = (hi[None] - freqs[:, None]) / (hi - mid)[None]
    fb = np.maximum(0.0, np.minimum(up, down))
    return fb / np.maximum(fb.sum(axis=0, keepdims=True), 1e-12)


def frames(x: np.ndarray, length: int = WIN, hop: int = HOP) -> np.ndarray:
    if x.shape[0] < length:
        x = np.pad(x, (0, length - x.shape[0]))
    n = 1 + (x.shape[0] - length) // hop
    idx = np.arange(length)[None] + hop * np.arange(n)[:, None]
    return x[idx]


def power_spectrum(x: np.ndarray) -> np.ndarray:
    fr = frames(x.astype(np.float64))
    fr = fr - fr.mean(axis=1, keepdims=True)
    spec = np.fft.rfft(fr * np.hanning(WIN)[None], n=N_FFT, axis=1)
    return spec.real**2 + spec.imag**2


@lru_cache(maxsize=2)
def _window_autocorr(length: int) -> np.ndarray:
    w = np.hanning(length)
    ac = np.correlate(w, w, mode="full")[length - 1 :]
    return np.maximum(ac / ac[0], 1e-3)


def pitch(x: np.ndarray, fmin: float = 70.0, fmax: float = 500.0,
          select: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Autocorrelation F0 per 10 ms frame (40 ms analysis): returns (f0 Hz, voicing strength 0..1).
    With a boolean ``select`` over frames only those are analysed (the others get f0 = 0,
    voicing = 0); the analysed frames' values do not depend on ``select``."""
    fr = frames(x.astype(np.float64), length=640, hop=HOP)
    f0 = np.zeros(fr.shape[0])
    strength = np.zeros(fr.shape[0])
    idx = np.arange(fr.shape[0]) if select is None else np.flatnonzero(select[: fr.shape[0]])
    if idx.size == 0:
        return f0, strength
    fr = fr[idx]
    fr = fr - fr.mean(axis=1, keepdims=True)
    spec = np.fft.rfft(fr * np.hanning(640)[None], n=1280, axis=1)
    ac = np.fft.irfft(spec.real**2 + spec.imag**2, axis=1)[:, :640]
    ac0 = np.maximum(ac[:, :1], 1e-12)
    r = ac / ac0 / _window_autocorr(640)[None]
    lo, hi = int(SR / fmax), int(SR / fmin)
    seg = r[:, lo:hi]
    f0[idx] = SR / (np.argmax(seg, axis=1) + lo)
    strength[idx] = np.clip(seg.max(axis=1), 0.0, 1.0)
    return f0, strength


def pool_speech(frame_probs: np.ndarray) -> np.ndarray:
    """Window-level speech statistics from Silero frame probabilities of the real audio."""
    p = np.clip(np.asarray(frame_probs, dtype=np.float64), 1e-6, 1 - 1e-6)
    if p.size == 0:
        return np.array([-_LOGIT_CLIP, -_LOGIT_CLIP, 0.0])
    lg = np.clip(np.log(p / (1 - p)), -_LOGIT_CLIP, _LOGIT_CLIP)
    k = max(1, int(np.ceil(0.2 * lg.size)))
    top = np.sort(lg)[-k:]
    return np.array([top.mean(), lg.mean(), float((p > 0.5).mean())])


def _wstats(v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ws = w / max(w.sum(), 1e-12)
    mean = (ws[:, None] * v).sum(axis=0)
    std = np.sqrt(np.maximum((ws[:, None] * (v - mean) ** 2).sum(axis=0), 0.0))
    return mean, std


def latent(audio: np.ndarray, vad_probs: np.ndarray, window_fraction: float) -> np.ndarray:
    """128-d latent of a canonical window's real audio. ``vad_probs`` are Silero probabilities of
    consecutive 512-sample chunks of ``audio``."""
    x = np.asarray(audio, dtype=np.float64)
    out = np.zeros(LATENT_DIM, dtype=np.float64)
    if x.shape[0] < WIN:
        return out.astype(np.float32)
    pw = power_spectrum(x)
    mel = np.log(pw @ mel_filters() + 1e-10)
    t = mel.shape[0]
    centers = np.arange(t) * HOP + WIN // 2
    vad = np.asarray(vad_probs, dtype=np.float64)
    frame_vad = vad[np.minimum(centers // 512, vad.size - 1)] if vad.size else np.zeros(t)
    log_e = np.log(pw.sum(axis=1) + 1e-10)
    loud = log_e > (log_e.max() - 9.0)  # within about 40 dB of the loudest frame
    w = (0.05 + frame_vad) * loud
    if w.sum() <= 0:
        w = np.ones(t)
    m_mean, m_std = _wstats(mel, w)
    out[:N_MELS] = m_mean - m_mean.mean()
    out[N_MELS : 2 * N_MELS] = m_std
    candidates = loud & (frame_vad > 0.3)  # only these frames can count as voiced below
    f0, voicing = pitch(x, select=candidates)
    f0, voicing = f0[:t], voicing[:t]
    voiced = (voicing > 0.45) & candidates[: f0.size]
    p = out[2 * N_MELS :]
    if voiced.sum() >= 3:
        lf = np.log(f0[voiced])
        p[0], p[1], p[2] = np.median(lf), np.quantile(lf, 0.1), np.quantile(lf, 0.9)
        p[3] = lf.std()
        tt = np.nonzero(voiced)[0] * HOP / SR
        p[4] = np.polyfit(tt, lf, 1)[0] if np.ptp(tt) > 0 else 0.0
    else:
        p[0] = p[1] = p[2] = np.log(100.0)
    p[5] = float(voiced.mean())
    p[6] = float(np.abs(np.diff(mel, axis=0)).mean()) if t > 1 else 0.0
    freqs = np.linspace(0.0, SR / 2.0, N_FFT // 2 + 1)
    cen = (pw * freqs[None]).sum(axis=1) / np.maximum(pw.sum(axis=1), 1e-12) / 1000.0
    cm, cs = _wstats(cen[:, None], w)
    p[7], p[8] = cm[0], cs[0]
    flat = np.exp(np.log(pw + 1e-12).mean(axis=1)) / np.maximum(pw.mean(axis=1), 1e-12)
    p[9] = float(_wstats(flat[:, None], w)[0][0])
    p[10] = float(log_e[loud].std()) if loud.sum() > 1 else 0.0
    hi_band = pw[:, freqs >= 2000].sum(axis=1)
    lo_band = pw[:, (freqs >= 80) & (freqs < 2000)].sum(axis=1)
    p[11] = float(_wstats(np.log((hi_band + 1e-10) / (lo_band + 1e-10))[:, None], w)[0][0])
    env = np.exp(log_e / 2.0)
    if env.size >= 32:
        spec_env = np.abs(np.fft.rfft(env - env.mean()))
        mod_f = np.fft.rfftfreq(env.size, d=HOP / SR)
        band = (mod_f >= 2.0) & (mod_f <= 8.0)
        p[12] = float(spec_env[band].sum() / max(spec_env[1:].sum(), 1e-12))
    p[13] = float((vad > 0.5).mean()) if vad.size else 0.0
    p[14] = float(vad.mean()) if vad.size else 0.0
    p[15] = float(window_fraction)
    return out.astype(np.float32)
