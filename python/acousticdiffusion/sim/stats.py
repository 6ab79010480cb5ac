"""Statistics of an ODAS stream against ground truth, the same for real captures and simulations.

All angles in the ODAS array frame. Definitions (docs/simulator.md):

* track error: per SST track-hop with activity >= 0.5 and elevation below the near-vertical limit,
  the signed azimuth difference to the nearest true source;
* lifetime: first to last hop of a track id; linger: death minus the end of the associated source's
  last sound before it (tracks alive at the end of the stream are censored and left out);
* birth delay: first hop of a source's first track minus the onset of the sound it was born in;
* duplicates: tracks born while their source already has a live track; phantoms: tracks whose
  median elevation is above the near-vertical limit;
* SSL: error of the strongest potential to the nearest sounding source, the share within 10 deg,
  energies of potentials near sources and of idle potentials, elevation of idle potentials.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap

F64 = npt.NDArray[np.float64]
HOP_S = 128 / 16000
CAPTURES = ("caller_only", "caller_vs_phone", "caller_vs_speaker", "rotating_caller")  # the real captures fitted
STATIC = ("caller_only", "caller_vs_phone", "caller_vs_speaker")
ROTATING = "rotating_caller"
NEAR_VERTICAL_DEG = 70.0
MIN_ACTIVITY = 0.5
MIN_ENERGY = 0.15


@dataclasses.dataclass(frozen=True)
class TruthSource:
    name: str
    cls: str
    az: F64  # (N,) radians per hop, array frame
    el: F64  # (N,)
    active: npt.NDArray[np.bool_]  # (N,) from the active intervals


def truth_from_json(path: str | Path, n_hops: int, timestamps: npt.NDArray[np.int64] | None = None) -> list[TruthSource]:
    """Ground truth of a capture folder's truth.json, sampled at each hop (hop i = timeStamp i + 1)."""
    d = json.loads(Path(path).read_text())
    ts = np.arange(1, n_hops + 1) if timestamps is None else timestamps
    t = ts * HOP_S
    out = []
    for s in d["sources"]:
        if s.get("trajectory"):
            tr = s["trajectory"]
            az = np.interp(t, tr["t_s"], np.unwrap(np.radians(tr["azimuth_deg"])))
            el = np.interp(t, tr["t_s"], np.radians(tr["elevation_deg"]))
        else:
            az = np.full(t.shape, math.radians(s["azimuth_deg"]))
            el = np.full(t.shape, math.radians(s["elevation_deg"]))
        act = np.zeros(t.shape, dtype=bool)
        for on, off in s["active_intervals_s"]:
            act |= (t >= on) & (t <= off)
        out.append(TruthSource(s["name"], s["class"], wrap(az), el, act))
    return out


def stream_stats(ssl: dict[str, np.ndarray], sst: dict[str, np.ndarray], truth: list[TruthSource]) -> dict[str, Any]:
    """Per-capture statistics (lists of samples and scalars) from parsed arrays and truth."""
    n = len(sst["timestamp"])
    h = np.asarray(sst["timestamp"], dtype=np.int64) - int(sst["timestamp"][0])
    tz = np.stack([np.degrees(s.az[h]) for s in truth])  # (K, N)
    active = np.stack([s.active[h] for s in truth])
    ids = np.asarray(sst["id"])
    az = np.degrees(np.asarray(sst["azimuth"]))
    el = np.degrees(np.asarray(sst["elevation"]))
    act = np.asarray(sst["activity"])
    out: dict[str, Any] = {"duration_s": n * HOP_S}

    # --- track-hop errors ---
    errs = []
    for k in range(ids.shape[1]):
        ok = (ids[:, k] != 0) & (act[:, k] >= MIN_ACTIVITY) & (el[:, k] < NEAR_VERTICAL_DEG)
        d = wrap(az[None, :, k] - tz, 360.0)  # (K, N)
        best = np.argmin(np.abs(d), axis=0)
        e = d[best, np.arange(n)]
        errs.append(e[ok])
    out["track_err_deg"] = np.concatenate(errs).tolist() if errs else []

    # --- tracks ---
    tracks = []
    for tid in sorted(int(i) for i in np.unique(ids) if i != 0):
        m = ids == tid
        hops = np.nonzero(m.any(axis=1))[0]
        t_az = az[m]
        t_el = el[m]
        med_el = float(np.median(t_el))
        d = wrap(np.median(t_az) - np.degrees(np.array([s.az[h[hops[0]]] for s in truth])), 360.0)
        src = int(np.argmin(np.abs(d)))
        tracks.append({"id": tid, "first": int(hops[0]), "last": int(hops[-1]), "src": src, "median_el": med_el,
                       "censored": bool(hops[-1] >= n - 1), "act": act[m].tolist(), "hops": hops,
                       "az": t_az, "el": t_el, "rows": np.nonzero(m)[0]})
    out["n_tracks"] = len(tracks)
    out["lifetime_s"] = [(t["last"] - t["first"] + 1) * HOP_S for t in tracks]
    lingers, births, on_frac = [], [], []
    per_track_med: list[float] = []
    per_track_std: list[float] = []
    per_track_el: list[float] = []
    dup_el: list[float] = []
    dup_on: list[float] = []
    dup, phantom = 0, 0
    live_by_src: dict[int, list[tuple[int, int]]] = {}
    for t in tracks:
        a = active[t["src"]]
        if t["median_el"] >= NEAR_VERTICAL_DEG:
            phantom += 1
            continue
        spans = live_by_src.setdefault(t["src"], [])
        is_dup = any(f <= t["first"] <= l for f, l in spans)
        spans.append((t["first"], t["last"]))
        if is_dup:
            dup += 1
            dup_el.append(t["median_el"] - np.degrees(np.median(truth[t["src"]].el)))
            src_on = a[t["hops"]]
            if src_on.any():
                dup_on.append(float(np.mean(np.asarray(t["act"])[src_on] >= MIN_ACTIVITY)))
            continue
        if not t["censored"]:
            ended = np.nonzero(a[: t["last"] + 1])[0]
            if ended.size:
                lingers.append((t["last"] - ended[-1]) * HOP_S)
        before = np.nonzero(~a[: t["first"] + 1])[0]
        onset = int(before[-1]) + 1 if before.size else 0
        if a[t["first"]] or (t["first"] - onset) * HOP_S < 1.0:
            births.append((t["first"] - onset) * HOP_S)
        t_err = wrap(t["az"] - np.degrees(truth[t["src"]].az[h[t["rows"]]]), 360.0)
        t_on = np.asarray(t["act"]) >= MIN_ACTIVITY
        if t_on.sum() >= 10:
            per_track_med.append(float(np.median(t_err[t_on])))
            per_track_std.append(float(np.std(t_err[t_on] - np.median(t_err[t_on]))))
            per_track_el.append(float(np.median(t["el"][t_on]) - np.degrees(np.median(truth[t["src"]].el))))
        tr_act = np.asarray(t["act"])
        src_on = a[t["hops"]]
        if src_on.any():
            on_frac.append(float(np.mean(tr_act[src_on] >= MIN_ACTIVITY)))
    out["linger_s"] = lingers
    out["birth_delay_s"] = births
    out["duplicates"] = dup
    out["phantoms"] = phantom
    out["primary_tracks"] = len(tracks) - dup - phantom
    out["activity_on_frac"] = on_frac
    out["track_median_err_deg"] = per_track_med
    out["track_jitter_deg"] = per_track_std
    out["track_elev_err_deg"] = per_track_el
    out["duplicate_elev_offset_deg"] = dup_el
    out["duplicate_activity_on_frac"] = dup_on
    out["first_id"] = tracks[0]["id"] if tracks else 0
    first_ids = [t["id"] for t in tracks]
    out["id_jumps"] = [b - a - 1 for a, b in zip(first_ids[:-1], first_ids[1:])]
    nv = (ids != 0) & (el >= NEAR_VERTICAL_DEG)
    out["near_vertical_track_hop_frac"] = float(nv.sum() / max((ids != 0).sum(), 1))

    # --- SSL ---
    pots = np.asarray(ssl["pots"])[1:]  # the first message is ODAS's dummy
    s_az = np.degrees(np.asarray(ssl["azimuth"]))[1:]
    s_el = np.degrees(np.asarray(ssl["elevation"]))[1:]
    e = pots[:, :, 3]
    hs = np.asarray(ssl["timestamp"], dtype=np.int64)[1:] - int(ssl["timestamp"][0])
    sa = np.stack([s.active[hs] for s in truth])
    sz = np.stack([np.degrees(s.az[hs]) for s in truth])
    any_on = sa.any(axis=0)
    top = np.argmax(e, axis=1)
    r = np.arange(len(hs))
    d = wrap(s_az[r, top][None, :] - sz, 360.0)
    d = np.where(sa, d, np.inf)
    best = np.argmin(np.abs(d), axis=0)
    top_err = d[best, r][any_on]
    out["ssl_top_err_deg"] = top_err[np.isfinite(top_err)].tolist()
    out["ssl_within10"] = float(np.mean(np.abs(top_err) <= 10.0)) if top_err.size else float("nan")
    near, det, peak = [], [], []
    for k, s in enumerate(truth):
        dd = np.abs(wrap(s_az - sz[k][:, None], 360.0))  # (N, P)
        hit = dd <= 10.0
        on = sa[k]
        det.append(float(np.mean(hit[on].any(axis=1))) if on.any() else float("nan"))  # one entry per source
        if on.any():
            near.extend(e[on][hit[on]].tolist())
            if s.cls != "telephone":
                pk = np.where(hit, e, -1.0).max(axis=1)[on]
                peak.extend(pk[pk >= 0].tolist())
    out["ssl_source_detect"] = det
    out["ssl_source_energy"] = near
    out["ssl_source_peak_energy"] = peak
    idle = ~any_on
    out["ssl_idle_energy"] = e[idle].ravel().tolist()
    out["ssl_idle_high_elev_frac"] = float(np.mean(s_el[idle] >= 50.0)) if idle.any() else float("nan")
    out["ssl_near_vertical_pot_frac"] = float(np.mean((s_el >= NEAR_VERTICAL_DEG) & (e >= MIN_ENERGY)))
    return out


def rotation_error_series(sst: dict[str, np.ndarray], truth: list[TruthSource]) -> np.ndarray:
    """Per hop: azimuth error (deg) of the live track nearest the truth, NaN where none."""
    az = np.degrees(np.asarray(sst["azimuth"]))
    ids = np.asarray(sst["id"])
    tz = np.degrees(truth[0].az)[: ids.shape[0]]
    d = wrap(az - tz[:, None], 360.0)
    d = np.where(ids != 0, d, np.nan)
    with np.errstate(all="ignore"):
        best = np.nanargmin(np.where(np.isnan(d), np.inf, np.abs(d)), axis=1)
    out = d[np.arange(d.shape[0]), best]
    out[(ids == 0).all(axis=1)] = np.nan
    return out
