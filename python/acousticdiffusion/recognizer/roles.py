"""Navigation roles from recognition (paper Sec. III-A): speech gates attraction, distress ranks.

* A source is ATTRACT when its speech logit clears the calibrated speech threshold (compared in logit
  space, ``speech_logit >= logit(speech_threshold)``), otherwise NEUTRAL. There is no AVOID role.
* An ATTRACT source's preference is ``beta + (1 - beta) * distress_prob``, in [beta, 1]; a NEUTRAL
  source's preference is 0. A calm speaker keeps preference >= beta: missing distress lowers
  priority, it never turns a person into an obstacle.
* The ranking sorts by role first (the gate), then preference, then speech margin (logit minus
  threshold logit), so the weaker distress cue can never lift a non-speech source above a speaker.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass


class Role(enum.Enum):
    ATTRACT = "ATTRACT"
    NEUTRAL = "NEUTRAL"


@dataclass(frozen=True)
class SourceRole:
    track_id: int
    role: Role
    preference: float  # in [beta, 1] for ATTRACT, 0 for NEUTRAL
    speech_margin: float  # speech logit minus the threshold logit
    rank: int  # 0 = most preferred


def logit(p: float) -> float:
    if not 0.0 < p < 1.0:
        raise ValueError(f"probability must be in (0, 1) for a logit, got {p}")
    return math.log(p / (1.0 - p))


def preference(distress_prob: float, beta: float) -> float:
    """Preference of a detected speaker: ``beta + (1 - beta) * distress_prob``."""
    if not 0.0 <= beta <= 1.0:
        raise ValueError(f"beta must be in [0, 1], got {beta}")
    d = min(max(float(distress_prob), 0.0), 1.0)
    return beta + (1.0 - beta) * d


def assign_roles(
    evidence: Mapping[int, tuple[float, float]],
    speech_threshold: float,
    beta: float,
) -> dict[int, SourceRole]:
    """``evidence`` maps track id -> (speech_logit, distress_prob). Returns each source's role."""
    thr = logit(speech_threshold)
    rows = []
    for tid, (speech_logit, distress_prob) in evidence.items():
        margin = float(speech_logit) - thr
        if not math.isfinite(margin):
            raise ValueError(f"speech_logit of track {tid} is not finite: {speech_logit}")
        attract = margin >= 0.0
        pref = preference(distress_prob, beta) if attract else 0.0
        rows.append((tid, Role.ATTRACT if attract else Role.NEUTRAL, pref, margin))
    order = sorted(rows, key=lambda r: (r[1] is not Role.ATTRACT, -r[2], -r[3], r[0]))
    return {r[0]: SourceRole(r[0], r[1], r[2], r[3], rank) for rank, r in enumerate(order)}
