"""Fit the embedded recognizer on the synthesized set together with the fit split of one or more
real-ODAS corpora (docs/corpus.md; e.g. the committed ``data/odas_corpus`` and a larger one recorded
with ``odas-corpus --seed 2``).

* The latent standardization comes from the synthesized speech clips only, as before, so the 128-d
  latent the shipped policies read does not move.
* Window speech head (3 pooled VAD statistics of the 10.24 s window): synthesized clips + every
  corpus decision window.
* Track speech head (``track_speech.py``: 7 streamed-VAD statistics + the standardized latent): the
  synthesized clips at 1 s and at their end, and every 0.5 s decision of every corpus fit track
  (label: the followed source is speech; phantom tracks are not).
* Distress probe: synthesized speech clips; with ``distress_from_corpus`` also the corpus speech
  decisions (callers distress, calm speakers calm). Off by default: on the corpus val tracks it did
  not separate callers from calm speakers better (60.4 % vs 61.4 % per decision) and it lost the
  held-out synthesized voices (68 % vs 93 %), docs/recognizer.md.

Both speech heads' biases are shifted so that their balanced-accuracy threshold is the checkpoint's
speech threshold (0.5, logit 0): the speech logit the windows carry keeps its meaning (>= 0 is
speech) whichever head made it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.audiosynth.labelled import Clip
from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedFeaturizer
from acousticdiffusion.recognizer.backends.embedded.features import LATENT_DIM
from acousticdiffusion.recognizer.canonicalize import WindowSpec, canonicalize
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint, Thresholds
from acousticdiffusion.recognizer.fit.corpus_eval import decision_inputs
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
from acousticdiffusion.recognizer.fit.embedded import embedded_checkpoint, featurize
from acousticdiffusion.recognizer.fit.logistic import LogisticModel, balanced_threshold, fit_logistic
from acousticdiffusion.recognizer.track_speech import TRACK_FEATURES, TrackSpeechSpec, clip_track_features
from acousticdiffusion.tomlconfig import ConfigError, check_int, check_numbers

log = logging.getLogger(__name__)

SPEECH_THRESHOLD = 0.5
SYNTH_AGES_S = (1.0, 1e9)  # a young track and the whole clip


@dataclass(frozen=True)
class CorpusFitConfig:
    """Regularization of the three heads, the evidence leak, the decision hop, batch and threads."""

    speech_l2: float = 1e-2
    track_l2: float = 3.0
    distress_l2: float = 3.0
    leak: float = 0.7
    distress_from_corpus: bool = False
    hop_s: float = 0.5
    batch: int = 32
    threads: int = 1

    def __post_init__(self) -> None:
        check_numbers("fit", self, "speech_l2", "track_l2", "distress_l2", "leak", strict=False)
        check_numbers("fit", self, "hop_s")
        check_int("fit", self, "batch", 1)
        check_int("fit", self, "threads", 1)
        if not self.leak < 1.0:
            raise ConfigError(f"[fit] `leak` = {self.leak!r}: must be in [0, 1) (1 never forgets)")


def _calibrated(model: LogisticModel, x: np.ndarray, y: np.ndarray) -> tuple[LogisticModel, float, float]:
    """Shift the bias so that the balanced threshold becomes ``SPEECH_THRESHOLD``; return the shifted
    model, the threshold before the shift and the accuracy at it."""
    p = sigmoid(model.logits(x))
    thr = balanced_threshold(p, y)
    shift = float(np.log(thr / (1 - thr)) - np.log(SPEECH_THRESHOLD / (1 - SPEECH_THRESHOLD)))
    shifted = LogisticModel(model.weights, model.bias - shift)
    acc = float(((p >= thr) == y.astype(bool)).mean())
    return shifted, thr, acc


def _synth_track_inputs(fz: EmbeddedFeaturizer, clips: Sequence[Clip], spec: WindowSpec, track_spec: TrackSpeechSpec,
                        batch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vad (n*2, 7), latent_raw (n*2, 128), labels (n*2,)) of the clips at ``SYNTH_AGES_S``."""
    vads, lats, ys = [], [], []
    for s in range(0, len(clips), batch):
        part = clips[s : s + batch]
        wins = [canonicalize(c.audio, c.sample_rate, spec) for c in part]
        real = [w.samples[w.samples.shape[0] - w.valid :] for w in wins]
        f = clip_track_features(fz.vad, real, at_s=SYNTH_AGES_S, spec=track_spec)
        for j, age in enumerate(SYNTH_AGES_S):
            cut = [r[: int(age * 16000)] for r in real]
            lat = fz([canonicalize(x, 16000, spec) for x in cut]).latent_raw
            vads.append(f[:, j])
            lats.append(lat)
            ys.append(np.array([c.speech for c in part], dtype=float))
    return np.concatenate(vads), np.concatenate(lats), np.concatenate(ys)


def fit_with_corpus(clips: Sequence[Clip], corpus: str | Path | Sequence[str | Path], spec: WindowSpec | None = None,
                    beta: float = 0.6,
                    cfg: CorpusFitConfig | None = None, progress: bool = False,
                    provenance: dict | None = None) -> RecognizerCheckpoint:
    cfg = cfg or CorpusFitConfig()
    spec = spec or WindowSpec()
    track_spec = TrackSpeechSpec(window_s=spec.window_s)
    fz = EmbeddedFeaturizer(threads=cfg.threads)
    feats = featurize(clips, spec, threads=cfg.threads, batch=16, progress=progress)
    y_speech = np.array([c.speech for c in clips], dtype=float)
    is_sp = y_speech.astype(bool)
    mean = feats.latent_raw[is_sp].astype(np.float64).mean(axis=0)
    std = np.maximum(feats.latent_raw[is_sp].astype(np.float64).std(axis=0), 1e-3)

    roots = [Path(corpus)] if isinstance(corpus, (str, Path)) else [Path(c) for c in corpus]
    if not roots:
        raise ValueError("fit_with_corpus: no corpus given")
    tracks = []
    for root in roots:
        if not (root / "manifest.json").is_file():
            raise ValueError(f"corpus {root}: no manifest.json (record one with `acousticdiffusion odas-corpus --out {root}`)")
        found = corpus_tracks(root, "fit")
        if not found:
            raise ValueError(f"corpus {root}: no labelled tracks in the fit split")
        log.info("corpus %s: %d fit tracks", root, len(found))
        tracks += found
    di = [d for d in decision_inputs(fz, tracks, spec, track_spec, cfg.hop_s, cfg.batch, progress=progress) if d.vad.shape[0]]
    c_vad = np.concatenate([d.vad for d in di])
    c_lat = np.concatenate([d.latent_raw for d in di]).astype(np.float64)
    c_stats = np.concatenate([d.speech_stats for d in di])
    c_y = np.concatenate([np.full(d.vad.shape[0], float(d.track.speech)) for d in di])
    c_dis = np.concatenate([np.full(d.vad.shape[0], float(d.track.role == "caller")) for d in di])

    # window speech head
    xs = np.concatenate([feats.speech_stats, c_stats])
    ys = np.concatenate([y_speech, c_y])
    speech, thr_w, acc_w = _calibrated(fit_logistic(xs, ys, l2=cfg.speech_l2), xs, ys)

    # track speech head
    s_vad, s_lat, s_y = _synth_track_inputs(fz, clips, spec, track_spec, 16)
    xt = np.concatenate([np.concatenate([s_vad, (s_lat - mean) / std], 1), np.concatenate([c_vad, (c_lat - mean) / std], 1)])
    yt = np.concatenate([s_y, c_y])
    track, thr_t, acc_t = _calibrated(fit_logistic(xt, yt, l2=cfg.track_l2), xt, yt)

    # distress probe
    z_s = (feats.latent_raw[is_sp].astype(np.float64) - mean) / std
    zd = z_s
    yd = np.array([c.distress for c in clips], dtype=float)[is_sp]
    if cfg.distress_from_corpus:
        zd = np.concatenate([zd, (c_lat[c_y.astype(bool)] - mean) / std])
        yd = np.concatenate([yd, c_dis[c_y.astype(bool)]])
    distress = fit_logistic(zd, yd, l2=cfg.distress_l2)
    p_d = sigmoid(distress.logits(zd))
    thr_d = balanced_threshold(p_d, yd)

    report = {
        "n_clips": len(clips), "n_speech": int(is_sp.sum()),
        "corpus": [str(r) for r in roots], "corpus_fit_tracks": len(di), "corpus_fit_decisions": int(c_y.size),
        "corpus_fit_speech_decisions": int(c_y.sum()),
        "fit_speech_accuracy": acc_w, "window_threshold_before_shift": thr_w,
        "fit_track_speech_accuracy": acc_t, "track_threshold_before_shift": thr_t,
        "fit_distress_accuracy": float(((p_d >= thr_d) == yd.astype(bool)).mean()),
        "distress_from_corpus": cfg.distress_from_corpus,
        "labels_seen": sorted({c.label for c in clips} | {d.track.cls for d in di}),
        **(provenance or {}),
    }
    log.info("embedded + corpus fit: %s", report)
    return embedded_checkpoint(
        spec, Thresholds(speech=SPEECH_THRESHOLD, distress=thr_d), speech, mean, std, distress, beta, report,
        extra_tensors={"track_speech_w": track.weights, "track_speech_b": np.array([track.bias])},
        extra_options={"track_speech": {"threshold": SPEECH_THRESHOLD, "leak": cfg.leak, "spec": asdict(track_spec),
                                        "features": list(TRACK_FEATURES) + [f"latent_{i}" for i in range(LATENT_DIM)]}})
