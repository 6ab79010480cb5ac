"""Fit the dataset's ``odas`` recognition model (``dataset/recognition.py``) on the real-ODAS corpus.

The shipped recognizer is replayed on every labelled track of the chosen split as the runtime runs
it (``recognizer.fit.corpus_eval.replay_decisions``); per class (and ``phantom``) the fit counts
whether the first decision is correct, how often a correct decision is followed by a wrong one and
a wrong one by a correct one (Laplace-smoothed), the mean and spread of the speech margin of
correct and of wrong decisions, and the distress the recognizer reports (its logit's mean and spread
per decision-index bin, and the lag-1 correlation of its standardized residual within a track). The
report adds what the model does not sample but a reader needs:
latency from birth to the first correct decision, error rates per competing source, how phantom and
duplicate tracks read, and re-birth (a source followed by more than one track in turn).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.dataset.recognition import (
    DISTRESS_BINS,
    POOLED,
    ClassStats,
    DistressStats,
    RecognitionStats,
    distress_bin,
)
from acousticdiffusion.logodds import logit, sigmoid
from acousticdiffusion.recognizer.fit.corpus_eval import TrackDecisions


def _mag(v: list[float], fallback: tuple[float, float]) -> tuple[float, float]:
    if len(v) < 2:
        return fallback
    return float(np.mean(v)), float(np.std(v))


def fit_distress(tracks: Sequence[np.ndarray], min_per_bin: int = 3) -> DistressStats | None:
    """The distress fit of one class from each track's per-decision distress probabilities; None with
    fewer than ``min_per_bin`` decisions in the first bin. A later bin with fewer takes the previous
    bin's numbers."""
    logits = [logit(t) for t in tracks if len(t)]
    by_bin: list[list[float]] = [[] for _ in range(DISTRESS_BINS)]
    for lg in logits:
        for k, v in enumerate(lg):
            by_bin[distress_bin(k)].append(float(v))
    if len(by_bin[0]) < min_per_bin:
        return None
    mean: list[float] = []
    std: list[float] = []
    for b, v in enumerate(by_bin):
        if len(v) >= min_per_bin or b == 0:
            mean.append(float(np.mean(v)))
            std.append(float(np.std(v)))
        else:
            mean.append(mean[-1])
            std.append(std[-1])
    num = den = 0.0
    for lg in logits:
        b = np.minimum(np.arange(lg.size), DISTRESS_BINS - 1)
        s = np.asarray(std)[b]
        z = np.where(s > 0, (lg - np.asarray(mean)[b]) / np.where(s > 0, s, 1.0), 0.0)
        num += float(np.sum(z[1:] * z[:-1]))
        den += float(np.sum(z[:-1] ** 2))
    rho = min(max(num / den, 0.0), 0.99) if den > 0 else 0.0
    return DistressStats(tuple(mean), tuple(std), rho)


def fit_stats(decisions: Sequence[TrackDecisions], hop_s: float = 0.5) -> RecognitionStats:
    first: dict[str, list[bool]] = defaultdict(list)
    brk: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    mend: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    mags: dict[str, tuple[list[float], list[float]]] = defaultdict(lambda: ([], []))
    distress: dict[str, list[np.ndarray]] = defaultdict(list)
    lat: dict[str, list[float]] = defaultdict(list)
    delay: list[float] = []
    by_other: dict[str, list[bool]] = defaultdict(list)
    dup: list[bool] = []
    tracks_per_source: dict[tuple[str, str], int] = defaultdict(int)
    phantoms: dict[str, int] = defaultdict(int)
    scenes: set[str] = set()
    for d in decisions:
        tr = d.track
        scenes.add(tr.scene)
        if d.t.size == 0:
            continue
        ok = d.attract == tr.speech
        c = tr.cls
        for key in (c, POOLED[tr.speech]):
            first[key].append(bool(ok[0]))
            for a, b in zip(ok[:-1], ok[1:]):
                row = brk[key] if a else mend[key]
                row[0] += int(a != b)
                row[1] += 1
            for o, m in zip(ok, d.margin):
                mags[key][0 if o else 1].append(abs(float(m)))
            if d.distress is not None:
                distress[key].append(np.asarray(d.distress, dtype=float))
        hit = np.flatnonzero(ok)
        for key in (c, POOLED[tr.speech]):
            lat[key].append(float(d.t[hit[0]] - tr.birth_t) if hit.size else float("inf"))
        delay.append(float(d.t[0] - tr.birth_t))
        for o in tr.others or ("none",):
            by_other[f"{'speech' if tr.speech else 'non-speech'} | {o}"] += list(ok)
        if tr.duplicate:
            dup += list(ok)
        if c == "phantom":
            phantoms[tr.scene] += 1
        else:
            tracks_per_source[(tr.scene, c)] += 1
    classes = {}
    for c in sorted(first):
        m_ok = _mag(mags[c][0], (3.0, 1.0))
        classes[c] = ClassStats(
            p_first=(sum(first[c]) + 1) / (len(first[c]) + 2),
            p_break=(brk[c][0] + 1) / (brk[c][1] + 2),
            p_mend=(mend[c][0] + 1) / (mend[c][1] + 2),
            mag_mean=(m_ok[0], _mag(mags[c][1], m_ok)[0]),
            mag_std=(m_ok[1], _mag(mags[c][1], m_ok)[1]),
            distress=fit_distress(distress[c]))

    def q(v: list[float], p: float) -> float:
        return float(np.percentile(v, p, method="higher")) if v else float("nan")

    report: dict[str, Any] = {
        "tracks": sum(len(v) for k, v in first.items() if k not in POOLED.values()),
        "scenes": len(scenes),
        "per_class": {c: {"tracks": len(first[c]), "decisions": len(mags[c][0]) + len(mags[c][1]),
                          "error_rate": len(mags[c][1]) / max(1, len(mags[c][0]) + len(mags[c][1])),
                          "latency_birth_to_correct_median_s": q(lat[c], 50),
                          "latency_birth_to_correct_p90_s": q(lat[c], 90),
                          "never_correct": int(np.isinf(lat[c]).sum())} for c in sorted(first)},
        "error_rate_by_competing_source": {k: {"decisions": len(v), "error_rate": 1.0 - float(np.mean(v))}
                                           for k, v in sorted(by_other.items())},
        "duplicate_tracks": {"decisions": len(dup), "error_rate": 1.0 - float(np.mean(dup)) if dup else float("nan")},
        "phantom_tracks_per_scene": sum(phantoms.values()) / max(1, len(scenes)),
        "rebirth": {"sources_tracked": len(tracks_per_source),
                    "sources_with_several_tracks": sum(1 for v in tracks_per_source.values() if v > 1),
                    "tracks_per_tracked_source": float(np.mean(list(tracks_per_source.values()))) if tracks_per_source else 0.0},
        "first_decision_after_birth_s": q(delay, 50),
    }
    return RecognitionStats(first_s=q(delay, 50), hop_s=hop_s, classes=classes, report=report)


def distress_curves(stats: RecognitionStats, decisions: Sequence[TrackDecisions],
                    k_max: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per speech class with a distress fit: the corpus's median distress probability at each of the
    first ``k_max`` decisions of a track (NaN where no track is that long) and the fitted model's
    median there (the sigmoid of the decision bin's mean logit: the sigmoid is monotone, so it maps
    the normal logit's median to the probability's)."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for c, row in sorted(stats.classes.items()):
        if row.distress is None or c in POOLED.values():
            continue
        series = [np.asarray(d.distress) for d in decisions
                  if d.track.cls == c and d.track.speech and d.distress is not None and d.t.size]
        if not series:
            continue
        emp = np.array([np.median([v[k] for v in series if v.size > k]) if any(v.size > k for v in series)
                        else np.nan for k in range(k_max)])
        fit = sigmoid(np.asarray(row.distress.mean)[np.minimum(np.arange(k_max), DISTRESS_BINS - 1)])
        out[c] = (emp, fit)
    return out


def plot_stats(stats: RecognitionStats, decisions: Sequence[TrackDecisions], path: str | Path) -> Path:
    """Left: P(correct) per decision index, corpus vs the fitted chain (its exact marginal); middle:
    the per-class first-decision and break/mend probabilities; right: the median distress probability
    per decision index of the speech classes, corpus vs the fitted model (the median of the sampled
    probability is the sigmoid of the bin's mean logit, as the sigmoid is monotone)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b, d_ax) = plt.subplots(1, 3, figsize=(16, 4))
    k_max = 20
    for c, row in sorted(stats.classes.items()):
        oks = [d.attract == d.track.speech for d in decisions if d.track.cls == c and d.t.size]
        emp = [np.mean([o[k] for o in oks if o.size > k]) if any(o.size > k for o in oks) else np.nan for k in range(k_max)]
        p = row.p_first
        model = []
        for _ in range(k_max):
            model.append(p)
            p = p * (1 - row.p_break) + (1 - p) * row.p_mend
        (line,) = a.plot(np.arange(k_max) * stats.hop_s + stats.first_s, emp, "o", ms=3, label=c)
        a.plot(np.arange(k_max) * stats.hop_s + stats.first_s, model, "-", color=line.get_color(), lw=1)
    a.set_xlabel("track age at the decision (s)")
    a.set_ylabel("P(decision correct)")
    a.set_title("corpus (dots) vs fitted chain (lines)")
    a.legend(fontsize=7, ncol=2)
    names = sorted(stats.classes)
    x = np.arange(len(names))
    for j, (key, lab) in enumerate((("p_first", "first correct"), ("p_break", "correct -> wrong"), ("p_mend", "wrong -> correct"))):
        b.bar(x + (j - 1) * 0.27, [getattr(stats.classes[n], key) for n in names], 0.27, label=lab)
    b.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    b.set_ylabel("probability")
    b.legend(fontsize=8)
    ages = np.arange(k_max) * stats.hop_s + stats.first_s
    for c, (emp, fit) in distress_curves(stats, decisions, k_max).items():
        (line,) = d_ax.plot(ages, emp, "o", ms=3, label=c)
        d_ax.step(ages, fit, where="mid", color=line.get_color(), lw=1)
    d_ax.set_xlabel("track age at the decision (s)")
    d_ax.set_ylabel("distress probability (median)")
    d_ax.set_ylim(-0.02, 1.02)
    d_ax.set_title("distress of speech tracks: corpus (dots) vs fit (steps)")
    d_ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
