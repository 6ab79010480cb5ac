"""Track continuity: a caller who pauses should not become a stranger.

ODAS ends a track after about 1.2-2 s of silence and gives the same voice a new id when it speaks
again; the recognizer would then need 0.5 s of the new track's audio before it can say anything, and
for that time the caller is NEUTRAL with no latent. ``TrackContinuity`` watches SST: when a track
without a recognition appears within ``within_rad`` (in the odom frame, so a turning robot does not
break it) of a track that ended less than ``keep_s`` ago and had one, the new track inherits that
recognition at once; the recognizer's own result for the new track replaces it as soon as it comes.
Only SST and odometry decide, so the runtime stays deterministic (replay gives the same paths).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from acousticdiffusion.angles import wrap
from acousticdiffusion.windows.assembler import OdomHistory
from acousticdiffusion.odas.observations import SstObs
from acousticdiffusion.windows.observations import RecognitionObs


@dataclasses.dataclass
class _Ended:
    track_id: int
    bearing: float  # odom frame
    t: float
    rec: RecognitionObs


class TrackContinuity:
    def __init__(self, within_rad: float, keep_s: float, hop_s: float) -> None:
        self.within_rad = within_rad
        self.keep_s = keep_s
        self.hop_s = hop_s
        self.inherited = 0
        self.reset()

    def reset(self) -> None:
        """Forget every track (after an ODAS restart its ids mean other sources)."""
        self._alive: dict[int, float] = {}  # live track -> last odom-frame bearing
        self._latest: dict[int, RecognitionObs] = {}
        self._ended: list[_Ended] = []

    @property
    def enabled(self) -> bool:
        return self.within_rad > 0 and self.keep_s > 0

    def on_recognition(self, r: RecognitionObs) -> None:
        self._latest[r.track_id] = r

    def on_sst(self, m: SstObs, odom: OdomHistory) -> list[RecognitionObs]:
        """Recognitions inherited by this message's new tracks (to push into the window builder)."""
        if not self.enabled:
            return []
        t = m.timestamp * self.hop_s
        pose = odom.at(t)
        yaw = pose[2] if pose is not None else 0.0
        here: dict[int, float] = {}
        for tid, az, ok in zip(m.ids.tolist(), m.azimuth.tolist(), m.accepted.tolist()):
            if tid and math.isfinite(az):
                here[tid] = az + yaw
        for tid in [k for k in self._alive if k not in here]:
            rec = self._latest.pop(tid, None)
            if rec is not None:
                self._ended.append(_Ended(tid, self._alive[tid], t, rec))
            del self._alive[tid]
        self._ended = [e for e in self._ended if t - e.t <= self.keep_s]
        out: list[RecognitionObs] = []
        accepted = {int(i) for i, ok in zip(m.ids.tolist(), m.accepted.tolist()) if i and ok}
        for tid, b in here.items():
            if tid in self._latest or tid not in accepted or not self._ended:
                continue
            d = np.array([abs(wrap(b - e.bearing)) for e in self._ended])
            j = int(np.argmin(d))
            if d[j] <= self.within_rad:
                e = self._ended.pop(j)
                r = RecognitionObs(t, tid, e.rec.speech_logit, e.rec.distress_prob, e.rec.latent)
                self._latest[tid] = r
                out.append(r)
                self.inherited += 1
        self._alive.update(here)
        return out
