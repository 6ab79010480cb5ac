"""The dataset's recognitions: perfect and at once (``oracle``), or as real ODAS tracks give them (``odas``).

``oracle`` (the default, what every shipped policy was trained on): one recognition per track,
0.5 s after its birth, the library clip's cached output. ``odas``: a recognition every ``hop_s``
from ``first_s`` after birth while the track lives, whose speech decision follows a two-state
Markov chain per track fitted on the real-ODAS corpus (``recognition_fit.py``): the first decision
is correct with probability ``p_first[class]``; a correct decision is followed by a wrong one with
``p_break[class]``, a wrong one by a correct one with ``p_mend[class]``. Errors come in runs (a
caller drowned by music reads as non-speech for many decisions), and a re-born track starts its
chain again; a class without tracks in the fit uses the pooled ``speech`` / ``non-speech`` row. The
speech logit's magnitude is drawn from a normal fitted per class and correctness
(``mag_mean``, ``mag_std``, folded at 0). The distress a decision carries is, where the class's row
has a ``distress`` fit, drawn as the runtime's recognizer reports it on real tracks (its leaky mean,
from under a second of audio at first): a normal logit per decision-index bin whose standardized
residual is AR(1) over the track's decisions (:class:`DistressStats`); without one it stays the
clip's cached distress. The latent stays the clip's. Phantom tracks use the ``phantom`` row. The
fitted numbers live in ``models/recognizer/odas_recognition.json`` (docs/simulator.md, section Recognition).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.resources import models_dir
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows.observations import RecognitionObs

MODELS = ("oracle", "odas")
STATS_FILE = Path("recognizer") / "odas_recognition.json"
STATS_FORMAT = "acousticdiffusion-recognition-model/1"
POOLED = {True: "speech", False: "non-speech"}
"""Rows pooled over every speech / non-speech class (phantom included), for classes without tracks."""


@dataclasses.dataclass(frozen=True)
class RecognitionConfig:
    """TOML table ``[recognition]``."""

    model: str = "oracle"
    """``oracle``: one perfect recognition 0.5 s after birth; ``odas``: the corpus-fitted model."""
    stats: str = ""
    """The fitted statistics (JSON); empty: the shipped ``models/recognizer/odas_recognition.json``."""

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ConfigError(f"[recognition] `model` = {self.model!r}: must be one of {', '.join(MODELS)}")


DISTRESS_BINS = 5
"""Decision-index bins of :class:`DistressStats`: the 1st, 2nd, 3rd, 4th decision, and every later one."""


def distress_bin(k: int) -> int:
    """The bin of a track's ``k``-th decision (0-based)."""
    return min(k, DISTRESS_BINS - 1)


@dataclasses.dataclass(frozen=True)
class DistressStats:
    """The distress logit of a track's decisions: ``mean[b] + std[b] z_k`` with ``b`` the decision's
    bin and ``z_k = rho z_(k-1) + sqrt(1 - rho^2) n_k`` (standard normal ``n``, ``z_0 = n_0``)."""

    mean: tuple[float, ...]
    std: tuple[float, ...]
    rho: float

    def __post_init__(self) -> None:
        if len(self.mean) != DISTRESS_BINS or len(self.std) != DISTRESS_BINS:
            raise ValueError(f"recognition stats `distress`: {len(self.mean)} means and {len(self.std)} stds, "
                             f"expected {DISTRESS_BINS} of each")
        if not all(math.isfinite(m) for m in self.mean) or not all(math.isfinite(v) and v >= 0 for v in self.std):
            raise ValueError(f"recognition stats `distress`: mean {list(self.mean)} / std {list(self.std)} "
                             f"must be finite, std >= 0")
        if not 0.0 <= self.rho < 1.0:
            raise ValueError(f"recognition stats `distress.rho` = {self.rho}: must be in [0, 1)")

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Distress probabilities of a track's first ``n`` decisions."""
        noise = rng.standard_normal(n)
        z = np.empty(n)
        c = math.sqrt(1.0 - self.rho * self.rho)
        for k in range(n):
            z[k] = noise[k] if k == 0 else self.rho * z[k - 1] + c * noise[k]
        b = np.minimum(np.arange(n), DISTRESS_BINS - 1)
        logit = np.asarray(self.mean)[b] + np.asarray(self.std)[b] * z
        return sigmoid(logit)


@dataclasses.dataclass(frozen=True)
class ClassStats:
    p_first: float
    p_break: float
    p_mend: float
    mag_mean: tuple[float, float]  # (correct, wrong)
    mag_std: tuple[float, float]
    distress: DistressStats | None = None
    """None: the class's tracks keep the clip's cached distress (a stats file fitted before this existed)."""

    def __post_init__(self) -> None:
        for k in ("p_first", "p_break", "p_mend"):
            v = getattr(self, k)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"recognition stats `{k}` = {v}: must be in [0, 1]")


@dataclasses.dataclass(frozen=True)
class RecognitionStats:
    first_s: float
    hop_s: float
    classes: dict[str, ClassStats]
    report: dict[str, Any]

    def row(self, cls: str, speech: bool | None = None) -> ClassStats:
        """The class's row; a class the fit saw no track of falls back to the pooled ``speech`` or
        ``non-speech`` row when ``speech`` is given."""
        got = self.classes.get(cls)
        if got is None and speech is not None:
            got = self.classes.get(POOLED[speech])
        if got is None:
            raise ValueError(f"recognition stats have no class {cls!r} (have {sorted(self.classes)})")
        return got

    def distress(self, cls: str, speech: bool) -> DistressStats | None:
        """The class's distress fit, else the pooled ``speech`` / ``non-speech`` one, else None."""
        for key in (cls, POOLED[speech]):
            got = self.classes.get(key)
            if got is not None and got.distress is not None:
                return got.distress
        return None

    def to_json(self) -> dict[str, Any]:
        return {"format": STATS_FORMAT, "first_s": self.first_s, "hop_s": self.hop_s,
                "classes": {c: dataclasses.asdict(s) for c, s in sorted(self.classes.items())}, "report": self.report}

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str = "recognition stats") -> RecognitionStats:
        if d.get("format") != STATS_FORMAT:
            raise ValueError(f"{where}: format {d.get('format')!r}, expected {STATS_FORMAT!r}")
        try:
            rows = {c: ClassStats(float(r["p_first"]), float(r["p_break"]), float(r["p_mend"]),
                                  (float(r["mag_mean"][0]), float(r["mag_mean"][1])),
                                  (float(r["mag_std"][0]), float(r["mag_std"][1])),
                                  _distress_from_json(r.get("distress"))) for c, r in d["classes"].items()}
            out = cls(float(d["first_s"]), float(d["hop_s"]), rows, dict(d.get("report", {})))
        except (KeyError, TypeError, IndexError) as e:
            raise ValueError(f"{where}: malformed ({e!r})") from e
        if out.hop_s <= 0 or out.first_s < 0:
            raise ValueError(f"{where}: hop_s = {out.hop_s} must be > 0 and first_s = {out.first_s} >= 0")
        return out


def _distress_from_json(d: dict[str, Any] | None) -> DistressStats | None:
    if d is None:
        return None
    return DistressStats(tuple(float(v) for v in d["mean"]), tuple(float(v) for v in d["std"]), float(d["rho"]))


def stats_path(cfg: RecognitionConfig) -> Path:
    """The statistics file ``cfg`` names (``stats``, else the shipped one); FileNotFoundError if absent."""
    path = Path(cfg.stats) if cfg.stats else models_dir() / STATS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"[recognition] stats {path}: no such file (acousticdiffusion fit-recognition-model)")
    return path


def stats_fingerprint(cfg: RecognitionConfig) -> str:
    """SHA-256 of the statistics file's bytes: part of a dataset's content hash, so that refitted
    statistics make a new dataset instead of resuming one made with the old ones."""
    return hashlib.sha256(stats_path(cfg).read_bytes()).hexdigest()


def load_stats(cfg: RecognitionConfig) -> RecognitionStats:
    path = stats_path(cfg)
    return RecognitionStats.from_json(json.loads(path.read_text()), str(path))


def recognition_stats(cfg: RecognitionConfig) -> RecognitionStats | None:
    """None for the oracle model, else the fitted statistics."""
    return None if cfg.model == "oracle" else load_stats(cfg)


def track_recognitions(stats: RecognitionStats, cls: str, speech: bool, base: RecognitionObs, birth: float,
                       death: float, speech_threshold_logit: float, rng: np.random.Generator) -> list[RecognitionObs]:
    """The recognitions of one track of class ``cls`` alive from ``birth`` to ``death`` (stream time):
    ``base`` gives the track id, the latent and (without a distress fit) the distress."""
    row = stats.row(cls, speech)
    out: list[RecognitionObs] = []
    correct = bool(rng.random() < row.p_first)
    t = birth + stats.first_s
    while t <= death + 1e-9:
        k = 0 if correct else 1
        mag = abs(float(rng.normal(row.mag_mean[k], row.mag_std[k])))
        attract = correct == speech
        logit = speech_threshold_logit + (mag if attract else -mag)
        if not math.isfinite(logit):
            raise ValueError(f"recognition model made a non-finite logit for class {cls!r}")
        out.append(RecognitionObs(t, base.track_id, logit, base.distress_prob, base.latent))
        correct = bool(rng.random() >= row.p_break) if correct else bool(rng.random() < row.p_mend)
        t += stats.hop_s
    fit = stats.distress(cls, speech)
    if fit is not None and out:
        probs = fit.sample(len(out), rng)
        out = [dataclasses.replace(r, distress_prob=float(p)) for r, p in zip(out, probs)]
    return out
