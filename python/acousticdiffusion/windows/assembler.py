"""10 Hz tick assembly (paper Sec. III-B): at most the latest observation per track per tick.

Tick k covers ODAS hops whose time ``timestamp * hop / fs`` lies in ``((k - 1) / 10, k / 10]``
(integer arithmetic, no float drift). A tick carries the latest SSL message, the latest entry of
every SST track seen in it, the odometry pose at ``k / 10`` (latest sample at or before it) and the
latest recognition of each track available at that time.

``OnlineAssembler`` takes messages one at a time (as they arrive over TCP) and closes tick k once
every configured stream has passed it and odometry has reached its time (so a tick never takes a
stale pose because ODAS ran ahead of odometry). Ticks before the first odometry sample have no
pose to be placed at and are skipped (counted): ODAS starting before odometry is a normal start-up
order. ``assemble_batch`` does the same from whole parsed arrays with numpy grouping. Both build
ticks with ``make_tick`` and per-track entries with ``TrackObs.from_slot`` of the stream's one
``SstObs`` type, and produce equal ticks (tested).
"""

from __future__ import annotations

import bisect
import dataclasses
import logging
from collections.abc import Iterable, Sequence

import numpy as np

from acousticdiffusion.odas.captures import SslArrays, SstArrays
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.layout import TICK_S
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class TrackObs:
    """One track's entry in a tick: slot ``slot`` of the latest ``SstObs`` of that track in the tick."""

    track_id: int
    slot: int
    timestamp: int
    azimuth: float
    elevation: float
    activity: float
    accepted: bool

    @classmethod
    def from_slot(cls, sst: SstObs, s: int) -> TrackObs:
        return cls(int(sst.ids[s]), s, sst.timestamp, float(sst.azimuth[s]), float(sst.elevation[s]),
                   float(sst.activity[s]), bool(sst.accepted[s]))


@dataclasses.dataclass(frozen=True)
class TickObs:
    k: int
    t: float
    ssl: SslObs | None
    tracks: tuple[TrackObs, ...]  # sorted by track id
    pose: tuple[float, float, float] | None
    recognitions: dict[int, RecognitionObs]  # for tracks of this tick that have one


class OdomHistory:
    """Odometry samples in time order; ``at(t)`` = latest sample with time <= t (zero-order hold)."""

    def __init__(self, samples: Iterable[OdomObs] = ()) -> None:
        self._t: list[float] = []
        self._p: list[tuple[float, float, float]] = []
        for s in samples:
            self.push(s)

    def push(self, s: OdomObs) -> None:
        if self._t and s.t < self._t[-1]:
            raise ValueError(f"odometry out of order: t = {s.t} after {self._t[-1]}")
        self._t.append(s.t)
        self._p.append((s.x, s.y, s.yaw))

    def at(self, t: float) -> tuple[float, float, float] | None:
        i = bisect.bisect_right(self._t, t + 1e-9)
        return self._p[i - 1] if i else None

    @property
    def latest_t(self) -> float | None:
        return self._t[-1] if self._t else None

    def prune(self, t: float) -> None:
        """Forget samples that no ``at(t')`` with ``t' >= t`` can return (bounded memory in long runs)."""
        i = bisect.bisect_right(self._t, t + 1e-9) - 1
        if i > 0:
            del self._t[:i]
            del self._p[:i]

    def __len__(self) -> int:
        return len(self._t)


class RecognitionStore:
    def __init__(self, recs: Iterable[RecognitionObs] = ()) -> None:
        self._by: dict[int, tuple[list[float], list[RecognitionObs]]] = {}
        for r in recs:
            self.push(r)

    def push(self, r: RecognitionObs) -> None:
        ts, rs = self._by.setdefault(r.track_id, ([], []))
        i = bisect.bisect_right(ts, r.t)
        ts.insert(i, r.t)
        rs.insert(i, r)

    def at(self, track_id: int, t: float) -> RecognitionObs | None:
        got = self._by.get(track_id)
        if not got:
            return None
        i = bisect.bisect_right(got[0], t + 1e-9)
        return got[1][i - 1] if i else None

    def prune(self, t: float, forget_after_s: float = 600.0) -> None:
        """Keep, per track, the latest recognition at or before ``t`` and everything after it; forget
        tracks whose newest recognition is older than ``forget_after_s``."""
        for tid in list(self._by):
            ts, rs = self._by[tid]
            if ts[-1] < t - forget_after_s:
                del self._by[tid]
                continue
            i = bisect.bisect_right(ts, t + 1e-9) - 1
            if i > 0:
                del ts[:i]
                del rs[:i]

    def __len__(self) -> int:
        return sum(len(ts) for ts, _ in self._by.values())


@dataclasses.dataclass(frozen=True)
class TickClock:
    hop_size: int = 128
    sample_rate: int = 16000

    @property
    def tick_samples(self) -> int:
        n = round(TICK_S * self.sample_rate)
        if abs(n - TICK_S * self.sample_rate) > 1e-9:
            raise ValueError(f"sample_rate {self.sample_rate} does not give an integer tick length")
        return int(n)

    def tick_of(self, timestamp: int) -> int:
        """ceil(timestamp * hop / tick_samples)."""
        return -((-timestamp * self.hop_size) // self.tick_samples)

    def time_of_tick(self, k: int) -> float:
        return k * self.tick_samples / self.sample_rate


def make_tick(k: int, clock: TickClock, ssl: SslObs | None, tracks: dict[int, TrackObs], odom: OdomHistory,
              recs: RecognitionStore) -> TickObs:
    t = clock.time_of_tick(k)
    ordered = tuple(tracks[tid] for tid in sorted(tracks))
    found = {tid: r for tid in sorted(tracks) if (r := recs.at(tid, t)) is not None}
    return TickObs(k, t, ssl, ordered, odom.at(t), found)


def _track_entries(sst: SstObs) -> list[TrackObs]:
    return [TrackObs.from_slot(sst, s) for s in range(sst.ids.shape[0]) if sst.ids[s] != 0]


class OnlineAssembler:
    """Push messages as they arrive; closed ticks come back in order."""

    def __init__(self, clock: TickClock | None = None, streams: Sequence[str] = ("ssl", "sst"), wait_for_odom: bool = True) -> None:
        self.clock = clock or TickClock()
        self.streams = tuple(streams)
        self.wait_for_odom = wait_for_odom
        self.odom = OdomHistory()
        self.recs = RecognitionStore()
        self._last_k = {s: None for s in self.streams}  # latest tick seen per stream
        self._ssl: dict[int, SslObs] = {}
        self._tracks: dict[int, dict[int, TrackObs]] = {}
        self._next = None  # lowest tick not yet closed
        self.skipped_before_odom = 0  # ticks closed before the first odometry sample (no pose)

    def push_odom(self, o: OdomObs) -> list[TickObs]:
        self.odom.push(o)
        return self._close(self._ready())

    def push_recognition(self, r: RecognitionObs) -> None:
        self.recs.push(r)

    def forget_recognitions(self) -> None:
        """Drop every recognition (the track ids they belong to are no longer valid)."""
        self.recs = RecognitionStore()

    def _seen(self, stream: str, k: int) -> list[TickObs]:
        prev = self._last_k[stream]
        if prev is not None and k < prev:
            raise ValueError(f"{stream} timestamps went back: tick {k} after tick {prev}")
        self._last_k[stream] = k
        if self._next is None:
            self._next = k
        return self._close(self._ready())

    def _ready(self) -> int | None:
        """The last tick that may close: every stream past it and, when waiting for it, odometry at its time."""
        if None in self._last_k.values():
            return None
        upto = min(v for v in self._last_k.values() if v is not None) - 1
        if self.wait_for_odom:
            lt = self.odom.latest_t
            if lt is None:
                return None
            upto = min(upto, int((lt + 1e-9) * self.clock.sample_rate // self.clock.tick_samples))
        return upto

    def push_ssl(self, m: SslObs) -> list[TickObs]:
        k = self.clock.tick_of(m.timestamp)
        self._ssl[k] = m
        return self._seen("ssl", k)

    def push_sst(self, m: SstObs) -> list[TickObs]:
        k = self.clock.tick_of(m.timestamp)
        bucket = self._tracks.setdefault(k, {})
        for e in _track_entries(m):
            bucket[e.track_id] = e
        return self._seen("sst", k)

    def _close(self, upto: int | None) -> list[TickObs]:
        out: list[TickObs] = []
        if upto is None or self._next is None:
            return out
        pending = sorted(set(self._ssl) | set(self._tracks))
        for k in pending:
            if k > upto:
                break
            tick = make_tick(k, self.clock, self._ssl.pop(k, None), self._tracks.pop(k, {}), self.odom, self.recs)
            if tick.pose is None:
                if not self.skipped_before_odom:
                    log.info("ODAS ticks before the first odometry sample are skipped (no pose to place them at); "
                             "the first is tick %d at t = %.2f s", tick.k, tick.t)
                self.skipped_before_odom += 1
                continue
            out.append(tick)
        self._next = max(self._next, upto + 1)
        horizon = self.clock.time_of_tick(self._next)
        self.odom.prune(horizon)
        self.recs.prune(horizon)
        return out

    def flush(self) -> list[TickObs]:
        """Close every open tick (end of stream), whatever odometry has reached."""
        ks = sorted(set(self._ssl) | set(self._tracks))
        return self._close(ks[-1]) if ks else []


def assemble_batch(ssl: SslArrays | None, sst: SstArrays | None, odom: Sequence[OdomObs],
                   recognitions: Sequence[RecognitionObs], clock: TickClock | None = None) -> list[TickObs]:
    """Ticks from whole parsed streams (``read_capture`` / ``parse_stream`` arrays) in one pass."""
    clock = clock or TickClock()
    hist = OdomHistory(odom)
    recs = RecognitionStore(recognitions)
    ssl_by: dict[int, SslObs] = {}
    tracks_by: dict[int, dict[int, TrackObs]] = {}
    if ssl is not None and len(ssl):
        ks = -((-ssl.timestamp.astype(np.int64) * clock.hop_size) // clock.tick_samples)
        last = np.nonzero(np.r_[ks[1:] != ks[:-1], True])[0]  # last message of each tick (time-ordered stream)
        for i in last:
            ssl_by[int(ks[i])] = ssl.obs(int(i))
    if sst is not None and len(sst):
        ts = sst.timestamp.astype(np.int64)
        ks = -((-ts * clock.hop_size) // clock.tick_samples)
        ids = sst.id.astype(np.int64)
        msg, slot = np.nonzero(ids != 0)
        # latest entry per (tick, track): order by (tick, id, message) and keep the last of each group
        key_k, key_id = ks[msg], ids[msg, slot]
        order = np.lexsort((msg, key_id, key_k))
        msg, slot, key_k, key_id = msg[order], slot[order], key_k[order], key_id[order]
        end = np.r_[(key_k[1:] != key_k[:-1]) | (key_id[1:] != key_id[:-1]), True] if msg.size else np.zeros(0, dtype=bool)
        obs: dict[int, SstObs] = {}
        for i, s, k, tid in zip(msg[end], slot[end], key_k[end], key_id[end]):
            m = obs.get(int(i))
            if m is None:
                m = obs[int(i)] = sst.obs(int(i))
            tracks_by.setdefault(int(k), {})[int(tid)] = TrackObs.from_slot(m, int(s))
        for k in set(ks.tolist()):
            tracks_by.setdefault(int(k), {})
    return [make_tick(k, clock, ssl_by.get(k), tracks_by.get(k, {}), hist, recs) for k in sorted(set(ssl_by) | set(tracks_by))]
