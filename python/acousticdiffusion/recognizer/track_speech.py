"""The fast speech decision: Silero VAD streamed over each track's own audio since its birth.

The 10.24 s canonical window is kept for the latent and distress (paper Sec. III-A), but the gate
no longer waits for it: each track's audio runs through Silero as it arrives (one 32 ms frame per
512 samples, the LSTM state carried over the track's life, all tracks in one batch), and the
decision reads seven statistics of the frame probabilities (``TRACK_FEATURES``): over the trailing
window (up to 10.24 s, only real audio, never padding) the mean of the top 20 % frame logits, the
mean frame logit and the fraction of frames > 0.5; over the last ``recent_s`` the top-20 % logit
mean and the fraction; the log of the number of frames > 0.5 in the window, and the log of the
track's age. A fitted logistic map (``TrackSpeechHead``) turns them into a speech logit whose
magnitude grows with evidence (more fired frames, an older track): ``confidence`` is its
probability.

Level: each track is normalized on the fly to ``target_rms`` by an exponential running RMS (time
constant ``rms_tau_s``); a track quieter than ``silence_rms`` is not amplified.

The same class featurizes fitting clips (``clip_track_features``) and live tracks, so offline and
online statistics cannot drift apart.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.recognizer.backends.embedded.silero import CHUNK, CONTEXT, SileroVad

TRACK_FEATURES = ("win_top_logit", "win_mean_logit", "win_fraction", "recent_top_logit", "recent_fraction",
                  "log_fired", "log_age")
FRAME_S = CHUNK / 16000
_LOGIT_CLIP = 8.0


@dataclass(frozen=True)
class TrackSpeechSpec:
    window_s: float = 10.24
    recent_s: float = 1.5
    rms_tau_s: float = 2.0
    target_rms: float = 0.05
    silence_rms: float = 1e-5

    def __post_init__(self) -> None:
        if not 0.0 < self.recent_s <= self.window_s:
            raise ValueError(f"TrackSpeechSpec.recent_s = {self.recent_s} must be in (0, window_s = {self.window_s}]")
        if self.rms_tau_s <= 0:
            raise ValueError(f"TrackSpeechSpec.rms_tau_s = {self.rms_tau_s} must be > 0")
        if not 0.0 < self.silence_rms < self.target_rms < 1.0:
            raise ValueError(f"TrackSpeechSpec: need 0 < silence_rms ({self.silence_rms}) < target_rms "
                             f"({self.target_rms}) < 1")

    @property
    def window_frames(self) -> int:
        return max(1, int(round(self.window_s / FRAME_S)))

    @property
    def recent_frames(self) -> int:
        return max(1, int(round(self.recent_s / FRAME_S)))


def _frame_logits(p: np.ndarray) -> np.ndarray:
    q = np.clip(np.asarray(p, dtype=np.float64), 1e-6, 1 - 1e-6)
    return np.clip(np.log(q / (1 - q)), -_LOGIT_CLIP, _LOGIT_CLIP)


def _top_mean(lg: np.ndarray) -> float:
    if lg.size == 0:
        return -_LOGIT_CLIP
    k = max(1, int(math.ceil(0.2 * lg.size)))
    return float(np.sort(lg)[-k:].mean())


def track_features(probs: np.ndarray, age_frames: int, spec: TrackSpeechSpec) -> np.ndarray:
    """The seven statistics of ``TRACK_FEATURES`` from a track's frame probabilities (oldest first;
    only the trailing ``window_frames`` are used) and its age in frames."""
    p = np.asarray(probs, dtype=np.float64)[-spec.window_frames :]
    if p.size == 0:
        return np.array([-_LOGIT_CLIP, -_LOGIT_CLIP, 0.0, -_LOGIT_CLIP, 0.0, 0.0, 0.0])
    lg = _frame_logits(p)
    rec = lg[-spec.recent_frames :]
    fired = int((p > 0.5).sum())
    return np.array([
        _top_mean(lg), float(lg.mean()), fired / p.size,
        _top_mean(rec), float((p[-spec.recent_frames :] > 0.5).mean()),
        math.log1p(fired), math.log(max(age_frames, 1) * FRAME_S / 0.5),
    ])


@dataclass(frozen=True)
class TrackSpeechHead:
    """Logistic map from ``TRACK_FEATURES`` and the window's standardized latent to a speech logit,
    with its calibrated threshold (a probability)."""

    weights: np.ndarray  # (7 + latent_dim,): the VAD statistics first, then the latent
    bias: float
    threshold: float

    def __post_init__(self) -> None:
        w = np.asarray(self.weights)
        if w.ndim != 1 or w.shape[0] < len(TRACK_FEATURES):
            raise ValueError(f"TrackSpeechHead.weights has shape {w.shape}, want ({len(TRACK_FEATURES)} + latent_dim,)")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"TrackSpeechHead.threshold = {self.threshold} must be in (0, 1)")

    @property
    def latent_dim(self) -> int:
        return int(np.asarray(self.weights).shape[0]) - len(TRACK_FEATURES)

    @property
    def threshold_logit(self) -> float:
        return math.log(self.threshold / (1 - self.threshold))

    def inputs(self, vad_feats: np.ndarray, latent: np.ndarray) -> np.ndarray:
        """The head's input rows: VAD statistics (n, 7) next to the latent (n, latent_dim)."""
        f = np.asarray(vad_feats, dtype=np.float64).reshape(-1, len(TRACK_FEATURES))
        z = np.asarray(latent, dtype=np.float64).reshape(f.shape[0], -1)
        if z.shape[1] != self.latent_dim:
            raise ValueError(f"latent has {z.shape[1]} values, the track speech head wants {self.latent_dim}")
        return np.concatenate([f, z], axis=1)

    def logits(self, vad_feats: np.ndarray, latent: np.ndarray) -> np.ndarray:
        return self.inputs(vad_feats, latent) @ np.asarray(self.weights, np.float64) + float(self.bias)


class _Track:
    def __init__(self, window_frames: int) -> None:
        self.pending = np.zeros(0, np.float32)
        self.context = np.zeros(CONTEXT, np.float32)
        self.state = np.zeros((2, 128), np.float32)
        self.probs: deque[float] = deque(maxlen=window_frames)
        self.frames = 0
        self.power: float | None = None
        self.consumed = 0  # samples of the track's audio taken in so far
        self.last_t = -math.inf


class TrackVad:
    """Per-track streaming Silero: ``push`` new audio (float, 16 kHz), ``run`` the whole 32 ms frames
    of every track in lock-step batches, ``features`` / ``probs`` per track."""

    def __init__(self, vad: SileroVad, spec: TrackSpeechSpec | None = None) -> None:
        self.vad = vad
        self.spec = spec or TrackSpeechSpec()
        self._tracks: dict[int, _Track] = {}
        self._alpha = 1.0 - math.exp(-FRAME_S / self.spec.rms_tau_s)

    def __contains__(self, track_id: int) -> bool:
        return track_id in self._tracks

    @property
    def track_ids(self) -> list[int]:
        return sorted(self._tracks)

    def push(self, track_id: int, audio: np.ndarray) -> None:
        tr = self._tracks.get(track_id)
        if tr is None:
            tr = self._tracks[track_id] = _Track(self.spec.window_frames)
        x = np.asarray(audio, dtype=np.float32).reshape(-1)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"audio of track {track_id} contains NaN or infinite samples")
        tr.pending = np.concatenate([tr.pending, x]) if tr.pending.size else x.copy()
        tr.consumed += x.size

    def push_total(self, track_id: int, trailing: np.ndarray, total: int, t: float) -> None:
        """Push what is new in ``trailing`` (the track's latest audio, ``total`` samples received in
        all): a scheduler window. A track whose total went back (its id restarted) starts afresh."""
        tr = self._tracks.get(track_id)
        if tr is not None and total < tr.consumed:
            del self._tracks[track_id]
            tr = None
        have = tr.consumed if tr is not None else 0
        new = min(total - have, trailing.shape[0])
        if new > 0:
            self.push(track_id, trailing[trailing.shape[0] - new :])
        if tr is None and track_id not in self._tracks:
            self._tracks[track_id] = _Track(self.spec.window_frames)
        self._tracks[track_id].consumed = max(self._tracks[track_id].consumed, total)
        self._tracks[track_id].last_t = t

    def forget(self, keep: Iterable[int]) -> None:
        k = set(keep)
        for tid in [t for t in self._tracks if t not in k]:
            del self._tracks[tid]

    def forget_older(self, t: float, age_s: float, keep: Iterable[int] = ()) -> None:
        """Forget tracks not pushed since ``t - age_s`` (they left SST), except those in ``keep``."""
        k = set(keep)
        self.forget([tid for tid, tr in self._tracks.items() if tr.last_t >= t - age_s or tid in k])

    def _gain(self, tr: _Track, chunk: np.ndarray) -> float:
        pw = float(np.mean(chunk.astype(np.float64) ** 2))
        tr.power = pw if tr.power is None else tr.power + self._alpha * (pw - tr.power)
        rms = math.sqrt(max(tr.power, 0.0))
        return 1.0 if rms < self.spec.silence_rms else self.spec.target_rms / rms

    def run(self, until_frames: int | None = None) -> None:
        """Run every whole pending frame (or only until each track has ``until_frames`` frames)."""
        while True:
            ready = [tid for tid, tr in self._tracks.items()
                     if tr.pending.size >= CHUNK and (until_frames is None or tr.frames < until_frames)]
            if not ready:
                return
            inp = np.empty((len(ready), CONTEXT + CHUNK), np.float32)
            state = np.empty((2, len(ready), 128), np.float32)
            for i, tid in enumerate(ready):
                tr = self._tracks[tid]
                chunk = tr.pending[:CHUNK]
                tr.pending = tr.pending[CHUNK:]
                x = np.clip(chunk * self._gain(tr, chunk), -1.0, 1.0).astype(np.float32)
                inp[i, :CONTEXT] = tr.context
                inp[i, CONTEXT:] = x
                tr.context = x[-CONTEXT:]
                state[:, i] = tr.state
            prob, nxt = self.vad.step(inp, state)
            for i, tid in enumerate(ready):
                tr = self._tracks[tid]
                tr.state = nxt[:, i]
                tr.probs.append(float(prob[i]))
                tr.frames += 1

    def probs(self, track_id: int) -> np.ndarray:
        return np.asarray(self._tracks[track_id].probs, dtype=np.float64)

    def frames(self, track_id: int) -> int:
        return self._tracks[track_id].frames

    def features(self, track_id: int) -> np.ndarray:
        tr = self._tracks[track_id]
        return track_features(np.asarray(tr.probs), tr.frames, self.spec)


def clip_track_features(vad: SileroVad, clips: Sequence[np.ndarray], at_s: Sequence[float] | None = None,
                        spec: TrackSpeechSpec | None = None) -> np.ndarray:
    """Stream each clip (float, 16 kHz) as a fresh track and return its ``TRACK_FEATURES`` at the end
    (``at_s=None``: shape (n, 7)) or at each age in ``at_s`` seconds (shape (n, len(at_s), 7); an age
    past a clip's end gives its final statistics)."""
    tv = TrackVad(vad, spec)
    for i, c in enumerate(clips):
        tv.push(i, c)
    if at_s is None:
        tv.run()
        return np.stack([tv.features(i) for i in range(len(clips))]) if clips else np.zeros((0, len(TRACK_FEATURES)))
    ages = [max(1, int(round(a * 16000)) // CHUNK) for a in at_s]
    out = np.zeros((len(clips), len(ages), len(TRACK_FEATURES)))
    for j in np.argsort(ages, kind="stable"):
        tv.run(until_frames=ages[j])
        for i in range(len(clips)):
            out[i, j] = tv.features(i)
    return out
