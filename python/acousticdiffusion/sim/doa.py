"""Hop-by-hop model of ODAS's SSL potentials and SST tracks (DESIGN.md section 4).

Input: per source and hop, the true direction in the ODAS array frame and whether the source sounds.
Output: per hop the 4 SSL potentials ``(x, y, z, E)`` and the 4 SST slots ``(id, xyz, activity)``,
plus which source each track id follows (-1 for a phantom) and, when source audio is given, the
separated audio per slot. What is modelled, each with a parameter in ``SimParams``:

* SSL: a sounding source yields a potential with probability ``ssl_detect_prob`` (times its class
  detectability), azimuth noise ``ssl_sigma_deg``; the other potentials are clutter (uniform azimuth,
  low/high elevation mixture, idle energy); potentials are not sorted.
* SST: a track is confirmed once its source's potentials pass probation (enough detections in the
  last hops), takes the lowest free slot and
  the next run-wide id after ``id_jump`` burnt probation ids; its azimuth is an alpha-beta tracker on
  the source's potentials (so it lags the robot's own rotation and, at activity 0, coasts at the rate
  it learned), plus a per-track bias and jitter; activity ~1 while the source sounds, 0 otherwise; it
  lingers at activity 0 for the inactivity limit (1.2-2 s by number of live tracks) and then dies
  (a later onset gets a new id); spontaneous dropouts; duplicate tracks of a source at a higher
  elevation; near-vertical phantom tracks.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.sim.params import SimParams

F64 = npt.NDArray[np.float64]
PHANTOM = -1


@dataclasses.dataclass(frozen=True)
class SimSource:
    """One source over the scene's hops (array frame)."""

    az: F64  # (N,) radians
    el: F64  # (N,) radians
    active: npt.NDArray[np.bool_]  # (N,) sounding in this hop
    level: float = 1.0  # energy factor of its potentials (1 = reference loudness)
    detectability: float = 1.0  # class factor on ssl_detect_prob (narrowband tones are hard to localize)
    audio: npt.NDArray[np.float32] | None = None  # (N * hop,) mono, for the separated stream


@dataclasses.dataclass
class SimStream:
    """What ODAS would send for one scene, as arrays (serialize with ``odas_format``)."""

    timestamp: npt.NDArray[np.int64]  # (N,) ODAS hop index
    ssl: F64  # (N, P, 4) x, y, z, E
    sst_id: npt.NDArray[np.int64]  # (N, S) 0 = empty
    sst_xyz: F64  # (N, S, 3)
    sst_activity: F64  # (N, S)
    track_source: dict[int, int]  # track id -> source index, PHANTOM for phantoms
    duplicates: set[int]  # ids of duplicate tracks
    separated: npt.NDArray[np.int16] | None  # (N, S, hop) or None


def unit(az: F64 | float, el: F64 | float) -> F64:
    az = np.asarray(az, dtype=np.float64)
    el = np.asarray(el, dtype=np.float64)
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)


def _unit1(az: float, el: float) -> tuple[float, float, float]:
    ce = math.cos(el)
    return ce * math.cos(az), ce * math.sin(az), math.sin(el)


@dataclasses.dataclass
class _Track:
    tid: int
    slot: int
    source: int  # index or PHANTOM
    est: float  # tracker azimuth (array frame, without bias)
    vel: float  # rad per hop
    bias: float
    el: float  # reported elevation offset (absolute for phantoms)
    last_active: int  # hop of last activity
    linger_hops: int
    duplicate: bool = False
    death_hop: int = -1  # phantoms: fixed end of activity
    jitter: float = 0.0  # AR(1) azimuth jitter state


class OdasSim:
    """ODAS over consecutive chunks of hops, with the track state carried between chunks.

    ``step`` takes the sources' next hops (every source the same number, always the same sources
    in the same order) and returns that chunk's ``SimStream`` (``track_source`` and ``duplicates``
    cumulative). One chunk of the whole scene draws exactly what ``simulate`` does; the closed-loop
    world calls it every few hops with directions from the robot's current pose.
    """

    def __init__(self, params: SimParams, rng: np.random.Generator, first_timestamp: int = 1) -> None:
        self.p = params
        self.rng = rng
        self.first_timestamp = int(first_timestamp)
        self.hop = 0  # global index of the next hop
        self.next_id: int | None = None  # drawn after the first chunk's SSL, as the batch model did
        self.tracks: dict[int, _Track] = {}
        self.track_source: dict[int, int] = {}
        self.duplicates: set[int] = set()
        self.pending_dup: list[tuple[int, int]] = []  # (hop, parent track id)
        self.has_track: list[bool] = []
        self.since: list[int] = []  # detections count for probation from this hop on
        self.history = np.zeros((0, 0), dtype=bool)  # (K, <= probation_hops) detections before this chunk
        self.last_ids: npt.NDArray[np.int64] | None = None  # SST ids of the previous hop (separated audio)

    def _new_id(self) -> int:
        p = self.p
        assert self.next_id is not None
        jump = int(self.rng.geometric(1.0 / (1.0 + p.id_jump_mean))) - 1 if p.id_jump_mean > 0 else 0
        tid = self.next_id + jump
        self.next_id = tid + 1
        return tid

    def _free_slot(self) -> int | None:
        used = {t.slot for t in self.tracks.values()}
        for k in range(self.p.slots):
            if k not in used:
                return k
        return None

    def _linger(self) -> int:
        p = self.p
        k = min(len(self.tracks), len(p.inactivity_limit_s)) - 1
        sec = p.inactivity_limit_s[max(k, 0)] + self.rng.uniform(-p.linger_jitter_s, p.linger_jitter_s)
        return max(1, int(round(sec / p.hop_s)))

    def step(self, sources: list[SimSource], n_hops: int | None = None) -> SimStream:
        """Simulate the next chunk; its length is the sources' (``n_hops``, when given, must agree), or
        ``n_hops`` for a scene without sources (ODAS still sends every hop: phantoms and silence)."""
        n = sources[0].az.shape[0] if sources else int(n_hops or 0)
        if sources and n_hops is not None and n != n_hops:
            raise ValueError(f"source 0: az/el/active must have shape ({n_hops},), got {sources[0].az.shape}")
        for i, s in enumerate(sources):
            if s.az.shape != (n,) or s.el.shape != (n,) or s.active.shape != (n,):
                raise ValueError(f"source {i}: az/el/active must have shape ({n},), got {s.az.shape}, {s.el.shape}, {s.active.shape}")
        if not self.has_track:
            self.has_track = [False] * len(sources)
            self.since = [0] * len(sources)
            self.history = np.zeros((len(sources), 0), dtype=bool)
        elif len(sources) != len(self.has_track):
            raise ValueError(f"the simulation has {len(self.has_track)} sources, this chunk {len(sources)}")
        return self._chunk(sources, n)

    def _chunk(self, sources: list[SimSource], n: int) -> SimStream:
        p, rng = self.p, self.rng
        S, P = p.slots, p.pots
        base = self.hop
        ssl = np.zeros((n, P, 4))
        sst_id = np.zeros((n, S), dtype=np.int64)
        sst_xyz = np.zeros((n, S, 3))
        sst_act = np.zeros((n, S))
        d2r = math.pi / 180.0

        # --- SSL: detections and clutter -------------------------------------------------------
        detected = np.zeros((len(sources), n), dtype=bool)
        meas = np.zeros((len(sources), n))
        n_on = np.sum([s.active for s in sources], axis=0) if sources else np.zeros(n)
        crowd = np.where(n_on >= 2, p.ssl_multi_source_factor, 1.0)
        for i, s in enumerate(sources):
            pd = np.minimum(1.0, p.ssl_detect_prob * s.detectability * crowd)
            detected[i] = s.active & (rng.random(n) < pd)
            meas[i] = s.az + rng.normal(0.0, p.ssl_sigma_deg * d2r, n)
        # clutter for every pot, overwritten by detections
        c_az = rng.uniform(-np.pi, np.pi, (n, P))
        high = rng.random((n, P)) < p.clutter_high_elev_frac
        c_el = np.where(high, rng.uniform(50.0, 90.0, (n, P)), rng.uniform(5.0, 50.0, (n, P))) * d2r
        c_e = np.clip(rng.normal(p.clutter_energy_mean, p.clutter_energy_std, (n, P)), 0.0, 1.0)
        ssl[:, :, :3] = unit(c_az, c_el)
        ssl[:, :, 3] = c_e
        order = np.argsort(rng.random((n, P)), axis=1)  # random pot order per hop
        deciles = np.linspace(0.0, 1.0, len(p.ssl_energy_quantiles))
        if sources:
            k = len(sources)
            levels = np.array([s.level for s in sources])[:, None]
            energy = np.clip(np.interp(rng.random((k, n)), deciles, p.ssl_energy_quantiles) * levels, 0.0, 1.0)
            elev = np.stack([s.el for s in sources]) + rng.normal(p.ssl_elev_bias_deg, p.ssl_elev_sigma_deg, (k, n)) * d2r
            elev = np.clip(elev, 0.0, 89.0 * d2r)
            masked = np.where(detected, energy, -1.0)
            ranked = np.argsort(-masked, axis=0, kind="stable")  # strongest detected sources first
            cols = np.arange(n)
            for r in range(min(P, k)):
                src = ranked[r]
                ok = masked[src, cols] >= 0.0
                h = cols[ok]
                j = order[h, r]
                ssl[h, j, :3] = unit(meas[src[ok], h], elev[src[ok], h])
                ssl[h, j, 3] = energy[src[ok], h]
        if n and base == 0:
            ssl[0] = (0.0, 0.0, 1.0, 0.0)  # ODAS's first message is a dummy

        # --- SST: tracks ------------------------------------------------------------------------
        if self.next_id is None:
            self.next_id = 1 + int(rng.integers(0, max(p.id_start_max, 1)))
        tracks, track_source, duplicates, pending_dup = self.tracks, self.track_source, self.duplicates, self.pending_dup
        has_track, since = self.has_track, self.since
        # detections of the previous hops (at most a probation window) then this chunk's, cumulated
        past = self.history
        allp = np.concatenate([past, detected], axis=1)
        cum = np.concatenate([np.zeros((len(sources), 1), dtype=np.int64), np.cumsum(allp, axis=1)], axis=1)
        off = base - past.shape[1]  # global hop of column 0 of ``allp``
        need = max(1, int(math.ceil(p.probation_frac * p.probation_hops)))
        phantom_p = p.phantom_rate_per_s * p.hop_s
        dropout_p = p.dropout_rate_per_s * p.hop_s

        for j in range(n):
            h = base + j  # global hop
            if h == 0:
                continue
            # births: a source's potentials pass probation
            for i, s in enumerate(sources):
                if has_track[i] or not s.active[j]:
                    continue
                lo = max(h + 1 - p.probation_hops, since[i], off)
                if cum[i, h + 1 - off] - cum[i, lo - off] < need:
                    continue
                slot = self._free_slot()
                if slot is None:
                    continue
                tid = self._new_id()
                tracks[tid] = _Track(tid, slot, i, float(meas[i, j]), 0.0,
                                     float(rng.normal(0.0, p.track_bias_sigma_deg) * d2r),
                                     float(rng.normal(p.track_elev_bias_deg, p.track_elev_sigma_deg) * d2r), h, 0)
                track_source[tid] = i
                has_track[i] = True
                if rng.random() < p.duplicate_prob:
                    delay = rng.uniform(p.duplicate_delay_min_s, p.duplicate_delay_max_s)
                    pending_dup.append((h + int(round(delay / p.hop_s)), tid))
            for due, parent in list(pending_dup):
                if due == h:
                    pending_dup.remove((due, parent))
                    par = tracks.get(parent)
                    slot = self._free_slot()
                    if par is not None and slot is not None and sources[par.source].active[j]:
                        tid = self._new_id()
                        tracks[tid] = _Track(tid, slot, par.source, par.est, par.vel,
                                             par.bias + float(rng.normal(0.0, p.duplicate_az_sigma_deg) * d2r),
                                             par.el + p.duplicate_elev_offset_deg * d2r, h, 0, duplicate=True)
                        track_source[tid] = par.source
                        duplicates.add(tid)
            if rng.random() < phantom_p:
                slot = self._free_slot()
                if slot is not None:
                    tid = self._new_id()
                    life = max(1, int(rng.exponential(p.phantom_life_s) / p.hop_s))
                    tracks[tid] = _Track(tid, slot, PHANTOM, float(rng.uniform(-np.pi, np.pi)), 0.0, 0.0,
                                         float(rng.uniform(72.0, 89.0) * d2r), h, 0, death_hop=h + life)
                    track_source[tid] = PHANTOM
            # updates
            for tid in list(tracks):
                t = tracks[tid]
                if t.source == PHANTOM:
                    active = h < t.death_hop
                    az_rep = t.est + rng.normal(0.0, 3.0 * d2r)
                    el_rep = t.el
                    act = 1.0 if active and rng.random() < 0.7 else 0.0
                else:
                    s = sources[t.source]
                    if detected[t.source, j]:
                        innov = wrap(float(meas[t.source, j]) - t.est)
                        t.est = wrap(t.est + p.track_alpha * innov + t.vel)
                        t.vel += p.track_beta * innov
                    else:
                        t.est = wrap(t.est + t.vel)
                        t.vel *= p.coast_decay
                    active = bool(s.active[j])
                    on_frac = p.duplicate_activity_frac if t.duplicate else p.activity_on_frac
                    act = 1.0 if active and rng.random() < on_frac else 0.0
                    rho = p.track_jitter_corr
                    t.jitter = rho * t.jitter + math.sqrt(1.0 - rho * rho) * float(rng.normal(0.0, p.track_jitter_deg * d2r))
                    az_rep = t.est + t.bias + t.jitter
                    el_rep = min(max(float(s.el[j]) + t.el, 0.0), 89.0 * d2r)
                    if active and not t.duplicate and rng.random() < dropout_p:
                        del tracks[tid]
                        has_track[t.source] = False
                        since[t.source] = h + 1  # reborn after a new probation
                        continue
                if act > 0.5:
                    t.last_active = h
                    t.linger_hops = 0
                elif t.linger_hops == 0:
                    t.linger_hops = self._linger()
                if act <= 0.5 and h - t.last_active > t.linger_hops:
                    del tracks[tid]
                    if t.source != PHANTOM and not t.duplicate:
                        has_track[t.source] = False
                        since[t.source] = h + 1
                    continue
                sst_id[j, t.slot] = tid
                sst_xyz[j, t.slot] = _unit1(az_rep, el_rep)
                sst_act[j, t.slot] = act
        self.history = allp[:, max(0, allp.shape[1] - p.probation_hops):]
        ts = np.arange(self.first_timestamp + base, self.first_timestamp + base + n, dtype=np.int64)
        sep = None
        if sources and all(s.audio is not None for s in sources):
            sep = _separated(sources, sst_id, track_source, p, self.last_ids)
        if n:
            self.last_ids = sst_id[-1].copy()
        self.hop = base + n
        return SimStream(ts, ssl, sst_id, sst_xyz, sst_act, dict(track_source), set(duplicates), sep)


def simulate(sources: list[SimSource], params: SimParams, rng: np.random.Generator, first_timestamp: int = 1,
             n_hops: int | None = None) -> SimStream:
    """Simulate ODAS over ``n_hops`` hops (default: the sources' length) in one chunk."""
    sim = OdasSim(params, rng, first_timestamp)
    if not sources:
        return sim._chunk([], n_hops or 0)
    if n_hops is not None and sources[0].az.shape != (n_hops,):
        raise ValueError(f"source 0: az/el/active must have shape ({n_hops},), got {sources[0].az.shape}")
    return sim.step(sources)


def _separated(sources: list[SimSource], sst_id: npt.NDArray[np.int64], track_source: dict[int, int],
               p: SimParams, prev_ids: npt.NDArray[np.int64] | None = None) -> npt.NDArray[np.int16]:
    """Per slot: the tracked source's audio plus leakage of the others; one trailing hop after a track ends."""
    n, S = sst_id.shape
    hop = p.hop_size
    audio = np.stack([np.asarray(s.audio, dtype=np.float64)[: n * hop].reshape(n, hop) for s in sources])  # (K, n, hop)
    leak = 10.0 ** (p.leakage_db / 20.0)
    total = audio.sum(axis=0)
    out = np.zeros((n, S, hop))
    for h in range(n):
        for k in range(S):
            before = int(sst_id[h - 1, k]) if h > 0 else (int(prev_ids[k]) if prev_ids is not None else 0)
            tid = int(sst_id[h, k]) or before  # last hop after death
            if tid == 0:
                continue
            src = track_source.get(tid, PHANTOM)
            if src == PHANTOM:
                out[h, k] = leak * total[h]
            else:
                out[h, k] = audio[src, h] + leak * (total[h] - audio[src, h])
            out[h, k] += p.dc_offset_lsb / 32768.0
    return np.clip(np.round(out * 32768.0), -32768, 32767).astype(np.int16)
