"""Scoring a loop trial against the truth: the robot's approach and ODAS's own accuracy.

Robot: heading error (|bearing to the caller - heading| of the robot itself, every 0.1 s), windowed
error (minimum within each 10.24 s window, averaged, as the paper's closed loop), final and minimum
distance, time to come within 1 m. ODAS: from every SST message, the true azimuth of each source in
the array frame at that moment (from the robot's pose and the array extrinsic) against the live
tracks (id != 0, activity >= ``min_activity``): the nearest track's error to the caller, how often
the caller and each other source has a live track within ``tracked_deg``, how often the most active
track is the caller's, and which source each track follows (``associate``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from acousticdiffusion import metrics
from acousticdiffusion.angles import wrap
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odasloop.array import array_pose

F64 = npt.NDArray[np.float64]
TRACKED_DEG = 20.0
ASSOCIATE_DEG = 25.0


def heading_errors(poses: F64, target_xy: tuple[float, float]) -> F64:
    """(N,) degrees between each pose's heading and its bearing to ``target_xy``; poses (N, 4) = t, x, y, yaw."""
    b = np.arctan2(target_xy[1] - poses[:, 2], target_xy[0] - poses[:, 1])
    return np.degrees(np.abs(wrap(b - poses[:, 3])))


def approach(poses: F64, target_xy: tuple[float, float], window_s: float = 10.24) -> dict[str, Any]:
    err = heading_errors(poses, target_xy)
    dist = np.hypot(poses[:, 1] - target_xy[0], poses[:, 2] - target_xy[1])
    within = np.nonzero(dist <= 1.0)[0]
    win = metrics.windowed_error(poses[:, 0], err, window_s)
    return {
        "start_distance_m": float(dist[0]), "final_distance_m": float(dist[-1]), "min_distance_m": float(dist.min()),
        "time_to_1m_s": float(poses[within[0], 0]) if within.size else None,
        "mean_heading_error_deg": float(err.mean()), "final_heading_error_deg": float(err[-1]),
        "windowed_error_deg": float(win.mean()) if win.size else None,
        "heading_error_deg": err, "distance_m": dist,
    }


def true_azimuths(poses: F64, times: F64, sources_xyz: F64, base_height_m: float, extrinsic: OdasConfig) -> F64:
    """(T, S) azimuth (array frame, radians) of each source at each time (pose held from the last sample)."""
    idx = np.clip(np.searchsorted(poses[:, 0], times, side="right") - 1, 0, len(poses) - 1)
    out = np.zeros((times.size, sources_xyz.shape[0]))
    for j, i in enumerate(idx):
        centre, yaw = array_pose((poses[i, 1], poses[i, 2], poses[i, 3]), base_height_m, extrinsic)
        d = sources_xyz - centre
        out[j] = wrap(np.arctan2(d[:, 1], d[:, 0]) - yaw)
    return out


def sst_arrays(sst: list[dict[str, Any]], hop_s: float, hop_offsets: list[int] | None = None) -> dict[str, np.ndarray]:
    """Stack parsed SST messages: t (loop time), id, activity, azimuth in the array frame (from xyz)."""
    if not sst:
        return {"t": np.zeros(0), "id": np.zeros((0, 0), np.int64), "activity": np.zeros((0, 0)), "azimuth": np.zeros((0, 0))}
    offs = hop_offsets or [0] * len(sst)
    ts = np.array([(m["timestamp"] + o) * hop_s for m, o in zip(sst, offs)])
    ids = np.stack([np.asarray(m["id"], np.int64) for m in sst])
    act = np.stack([np.asarray(m["activity"], np.float64) for m in sst])
    xyz = np.stack([np.asarray(m["xyz"], np.float64) for m in sst])
    return {"t": ts, "id": ids, "activity": act, "azimuth": np.arctan2(xyz[..., 1], xyz[..., 0])}


def odas_accuracy(sst: dict[str, np.ndarray], truth_az: F64, caller: int | None, caller_from_s: float,
                  min_activity: float = 0.5, tracked_deg: float = TRACKED_DEG) -> dict[str, Any]:
    """``truth_az`` (T, S) at the SST times; ``caller`` the caller's source index (None: no caller)."""
    live = (sst["id"] != 0) & (sst["activity"] >= min_activity)
    if sst["t"].size == 0:
        return {"messages": 0}
    err = np.degrees(np.abs(wrap(sst["azimuth"][:, :, None] - truth_az[:, None, :])))  # (T, slots, S)
    err = np.where(live[:, :, None], err, np.inf)
    nearest = err.min(axis=1)  # (T, S)
    tracked = nearest <= tracked_deg
    out: dict[str, Any] = {"messages": int(sst["t"].size), "with_live_track": float(live.any(axis=1).mean()),
                           "tracked_share": [float(x) for x in tracked.mean(axis=0)]}
    if caller is not None:
        after = sst["t"] >= caller_from_s
        has = live.any(axis=1) & after
        most = np.argmax(np.where(live, sst["activity"], -1.0), axis=1)
        most_on_caller = err[np.arange(err.shape[0]), most].argmin(axis=1) == caller
        out.update({
            "caller_tracked": float(tracked[after, caller].mean()) if after.any() else None,
            "caller_nearest_error_deg": float(np.median(nearest[has, caller])) if has.any() else None,
            "most_active_on_caller": float(most_on_caller[has].mean()) if has.any() else None,
        })
        others = [j for j in range(truth_az.shape[1]) if j != caller]
        out["distractor_tracked"] = float(tracked[:, others].mean()) if others else None
    return out


def associate(sst: dict[str, np.ndarray], truth_az: F64, names: list[str], min_activity: float = 0.5,
              within_deg: float = ASSOCIATE_DEG) -> dict[str, dict[str, Any]]:
    """Per track id: the source it follows (smallest median azimuth error over its live messages, if
    within ``within_deg``; else None: a phantom or a mixture), that error, and its life."""
    out: dict[str, dict[str, Any]] = {}
    live = (sst["id"] != 0) & (sst["activity"] >= min_activity)
    for tid in sorted(set(sst["id"][sst["id"] != 0].tolist())):
        rows, slots = np.nonzero((sst["id"] == tid) & live)
        all_rows = np.nonzero((sst["id"] == tid).any(axis=1))[0]
        rec: dict[str, Any] = {"first_t": float(sst["t"][all_rows[0]]), "last_t": float(sst["t"][all_rows[-1]]),
                               "live_messages": int(rows.size), "source": None, "median_error_deg": None}
        if rows.size:
            e = np.degrees(np.abs(wrap(sst["azimuth"][rows, slots][:, None] - truth_az[rows])))
            med = np.median(e, axis=0)
            j = int(np.argmin(med))
            rec["median_error_deg"] = float(med[j])
            if med[j] <= within_deg:
                rec["source"] = names[j]
        out[str(tid)] = rec
    return out


def summary_row(result: dict[str, Any]) -> dict[str, Any]:
    """The numbers Table VI prints for one trial (None stays None)."""
    a, o = result["approach"], result["odas"]
    r = lambda v, n: None if v is None else round(float(v), n)  # noqa: E731
    return {"final_m": r(a["final_distance_m"], 2), "min_m": r(a["min_distance_m"], 2), "t1m_s": r(a["time_to_1m_s"], 1),
            "heading_deg": r(a["mean_heading_error_deg"], 1), "windowed_deg": r(a["windowed_error_deg"], 1),
            "caller_tracked": r(o.get("caller_tracked"), 2), "most_active_on_caller": r(o.get("most_active_on_caller"), 2),
            "late_hops": result["pacing"]["late_hops"], "odas_restarts": result["odas_restarts"]}

