"""Decisions on the corpus's real separated tracks, as the runtime would make them, and their scores.

``replay_decisions`` runs any recognizer on every track as the runtime calls it (a due window every
``hop_s`` of a track's audio): an older checkpoint gives today's gate (the window head on the
trailing 10.24 s canonical window), one with a track speech head the fast accumulated decision. It
returns one ``TrackDecisions`` per track: the decision times (stream time) and speech margins
(logit minus the threshold logit; >= 0 is ATTRACT). ``decision_inputs`` computes the heads' inputs
at the same decisions, for fitting. ``score`` turns them into the report's tables: ATTRACT rates per
class, per distractor and per level, and the latency from a caller's first sound to its first
ATTRACT.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedFeaturizer
from acousticdiffusion.recognizer.backends.embedded.features import LATENT_DIM
from acousticdiffusion.recognizer.canonicalize import WindowSpec, canonicalize, to_float_audio
from acousticdiffusion.recognizer.fit.corpus_tracks import HOP, CorpusTrack
from acousticdiffusion.recognizer.interface import Recognizer
from acousticdiffusion.recognizer.scheduler import DueWindow, decision_ends
from acousticdiffusion.recognizer.track_speech import TRACK_FEATURES, TrackSpeechSpec, TrackVad


@dataclass(frozen=True)
class TrackDecisions:
    track: CorpusTrack
    t: np.ndarray  # (n,) stream time of each decision
    margin: np.ndarray  # (n,) speech logit minus threshold logit
    distress: np.ndarray | None = None  # (n,) distress probability of each decision

    @property
    def attract(self) -> np.ndarray:
        return self.margin >= 0.0


def _decision_ends(track: CorpusTrack, hop_s: float, first_s: float | None = None) -> list[int]:
    step = int(round(hop_s * 16000))
    first = step if first_s is None else max(1, int(round(first_s * 16000)))
    return decision_ends(track.audio.size, step, first)


def _lockstep(tracks: Sequence[CorpusTrack], hop_s: float, first_s: float | None = None) -> list[list[tuple[int, int]]]:
    """Decision steps of all tracks side by side: step k lists (track index, end sample) of every
    track that has a k-th decision (each track its own stream, all batched together)."""
    ends = [_decision_ends(tr, hop_s, first_s) for tr in tracks]
    steps = max((len(e) for e in ends), default=0)
    return [[(i, e[k]) for i, e in enumerate(ends) if k < len(e)] for k in range(steps)]


def replay_decisions(rec: Recognizer, tracks: Sequence[CorpusTrack], hop_s: float = 0.5,
                     batch: int = 32, first_s: float | None = None) -> list[TrackDecisions]:
    """Every track through ``Recognizer.process`` as the runtime calls it: a due window (the
    trailing canonical window, its total sample count) every ``hop_s`` of the track's audio, the
    first after ``first_s`` (None: one hop; earlier, it may only open the gate). Tracks
    get distinct ids and run in lock-step batches; the margin is the emitted speech logit minus the
    threshold logit (with a track head: the accumulated fast decision)."""
    n = rec.spec.window_samples
    rec.reset_tracks()
    margin: list[list[float]] = [[] for _ in tracks]
    dist: list[list[float]] = [[] for _ in tracks]
    hop_samples = int(round(hop_s * 16000))
    for k, step in enumerate(_lockstep(tracks, hop_s, first_s)):
        for s in range(0, len(step), batch):
            # one time base for all tracks (the decision index): tracks of different scenes side by side
            due = [DueWindow(i + 1, (k + 1) * hop_s, tracks[i].audio[max(0, e - n) : e], e)
                   for i, e in step[s : s + batch]]
            got = rec.process(due, open_only_below=hop_samples)
            for d in due:
                margin[d.track_id - 1].append(got[d.track_id].speech_logit - rec.threshold_logit)
                dist[d.track_id - 1].append(got[d.track_id].distress_prob)
    out = []
    for i, tr in enumerate(tracks):
        t = np.array([tr.hop_t[e // HOP - 1] for e in _decision_ends(tr, hop_s, first_s)])
        out.append(TrackDecisions(tr, t, np.asarray(margin[i]), distress=np.asarray(dist[i])))
    return out


@dataclass(frozen=True)
class DecisionInputs:
    """What the heads see at each decision of one track: TRACK_FEATURES, raw latent, VAD stats."""

    track: CorpusTrack
    vad: np.ndarray  # (n, 7)
    latent_raw: np.ndarray  # (n, 128) before standardization
    speech_stats: np.ndarray  # (n, 3) the window head's pooled statistics


def decision_inputs(featurizer: EmbeddedFeaturizer, tracks: Sequence[CorpusTrack], spec: WindowSpec,
                    track_spec: TrackSpeechSpec, hop_s: float = 0.5, batch: int = 32,
                    progress: bool = False) -> list[DecisionInputs]:
    """Fitting inputs on the corpus, computed exactly as ``Recognizer.process`` does at run time
    (``progress``: a bar over the decisions)."""
    n = spec.window_samples
    tv = TrackVad(featurizer.vad, track_spec)
    vad: list[list[np.ndarray]] = [[] for _ in tracks]
    lat: list[list[np.ndarray]] = [[] for _ in tracks]
    stats: list[list[np.ndarray]] = [[] for _ in tracks]
    floats = [to_float_audio(tr.audio) for tr in tracks]
    steps = _lockstep(tracks, hop_s)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(len(st) for st in steps), desc="corpus decisions", unit="decision")
    for step in steps:
        for s in range(0, len(step), batch):
            part = step[s : s + batch]
            for i, e in part:
                tv.push_total(i, floats[i][max(0, e - n) : e], e, 0.0)
            tv.run()
            f = featurizer([canonicalize(tracks[i].audio[max(0, e - n) : e], 16000, spec) for i, e in part])
            for k, (i, _) in enumerate(part):
                vad[i].append(tv.features(i))
                lat[i].append(f.latent_raw[k])
                stats[i].append(f.speech_stats[k])
            if bar is not None:
                bar.update(len(part))
    if bar is not None:
        bar.close()
    return [DecisionInputs(tr, np.asarray(vad[i]).reshape(-1, len(TRACK_FEATURES)),
                           np.asarray(lat[i], np.float32).reshape(-1, LATENT_DIM), np.asarray(stats[i]).reshape(-1, 3))
            for i, tr in enumerate(tracks)]


def _rate(v: list[bool]) -> dict[str, float | int]:
    return {"n": len(v), "rate": float(np.mean(v)) if v else float("nan")}


def level_bin(level_db: float | None) -> str:
    if level_db is None:
        return "phantom"
    lo = int(np.floor(level_db / 4.0) * 4)
    return f"{lo}..{lo + 4} dB"


def score(decisions: Sequence[TrackDecisions]) -> dict:
    """Correct-decision rates (ATTRACT for speech, NEUTRAL otherwise) per class, per (class,
    distractor), per (speech?, level bin) and per (speech?, number of other sources in the scene:
    the bar's "with any one distractor present" is the 1 row); caller latency from first sound to the first ATTRACT
    of any of its tracks (a caller never attracted counts as a miss: ``latency_missed``)."""
    by_cls: dict[str, list[bool]] = defaultdict(list)
    by_dis: dict[str, list[bool]] = defaultdict(list)
    by_lvl: dict[str, list[bool]] = defaultdict(list)
    by_others: dict[str, list[bool]] = defaultdict(list)
    confusion: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    first: dict[tuple[str, str], float] = {}
    onset: dict[tuple[str, str], float] = {}
    birth: dict[tuple[str, str], float] = {}
    for d in decisions:
        tr = d.track
        ok = list(d.attract == tr.speech)
        by_cls[tr.cls] += ok
        by_dis[f"{tr.cls} | {tr.distractor}"] += ok
        by_lvl[f"{'speech' if tr.speech else 'non-speech'} | {level_bin(tr.level_db)}"] += ok
        by_others[f"{'speech' if tr.speech else 'non-speech'} | {len(tr.others)}"] += ok
        confusion[tr.cls][0] += int(d.attract.sum())
        confusion[tr.cls][1] += int((~d.attract).sum())
        if tr.role == "caller":
            key = (tr.scene, tr.cls)
            onset[key] = tr.onset_t
            birth[key] = min(birth.get(key, np.inf), tr.birth_t)
            hit = np.flatnonzero(d.attract)
            if hit.size:
                first[key] = min(first.get(key, np.inf), float(d.t[hit[0]]))
            else:
                first.setdefault(key, np.inf)
    lat = np.array([first[k] - onset[k] for k in sorted(first)])
    lat_birth = np.array([first[k] - birth[k] for k in sorted(first)])
    fin = lat[np.isfinite(lat)]
    speech_ok = [x for c, v in by_cls.items() if c.startswith(("caller", "speech")) for x in v]
    non_ok = [x for c, v in by_cls.items() if not c.startswith(("caller", "speech")) for x in v]
    return {
        "per_class": {c: _rate(v) for c, v in sorted(by_cls.items())},
        "per_distractor": {c: _rate(v) for c, v in sorted(by_dis.items())},
        "per_level": {c: _rate(v) for c, v in sorted(by_lvl.items())},
        "per_other_sources": {c: _rate(v) for c, v in sorted(by_others.items())},
        "confusion": {c: {"ATTRACT": a, "NEUTRAL": b} for c, (a, b) in sorted(confusion.items())},
        "speech_attract": _rate(speech_ok),
        "nonspeech_neutral": _rate(non_ok),
        "latency_s": [float(x) for x in lat],
        "latency_from_birth_s": [float(x) for x in lat_birth],
        "latency_median_s": float(np.median(lat)) if lat.size else float("nan"),
        "latency_p90_s": float(np.percentile(lat, 90, method="higher")) if lat.size else float("nan"),
        "latency_missed": int((~np.isfinite(lat)).sum()),
        "latency_callers": int(lat.size),
        "latency_finite_median_s": float(np.median(fin)) if fin.size else float("nan"),
    }
