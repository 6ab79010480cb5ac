"""Trajectory metrics of the paper (Sec. IV-V, DESIGN.md section 9), in numpy.

All positions are robot-frame metres (x forward, y left); angles in radians unless named ``_deg``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap


def endpoint_bearing_error(paths: npt.ArrayLike, targets: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """|bearing(end point) - bearing(target)| per window, radians in [0, pi]. paths (N, K, 2), targets (N, 2)."""
    p = np.asarray(paths, np.float64)[:, -1]
    t = np.asarray(targets, np.float64)
    return np.abs(wrap(np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(t[:, 1], t[:, 0])))


def ade(paths: npt.ArrayLike, expert: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Mean waypoint distance to the expert, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64) - np.asarray(expert, np.float64), axis=-1).mean(-1)


def fde(paths: npt.ArrayLike, expert: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Final waypoint distance to the expert, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64)[:, -1] - np.asarray(expert, np.float64)[:, -1], axis=-1)


def roughness(paths: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Mean squared second difference of the waypoints (m^2 per step^2), per window."""
    p = np.asarray(paths, np.float64)
    return (np.diff(p, n=2, axis=1) ** 2).sum(-1).mean(-1)


def displacement(paths: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Distance of the end point from the robot, per window."""
    return np.linalg.norm(np.asarray(paths, np.float64)[:, -1], axis=-1)


def bearing_of(points: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """atan2(y, x) of (..., 2) points."""
    p = np.asarray(points, np.float64)
    return np.arctan2(p[..., 1], p[..., 0])


def within(errors: npt.ArrayLike, limit_deg: float) -> npt.NDArray[np.bool_]:
    """errors (radians) <= limit (degrees)."""
    return np.asarray(errors, np.float64) <= math.radians(limit_deg)


def caller_directed(paths: npt.ArrayLike, caller: npt.ArrayLike, others: npt.ArrayLike,
                    others_mask: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """The caller is the source nearest in bearing to the end point (ties count for the caller).

    ``others`` (N, M, 2) are the other sources' positions, ``others_mask`` (N, M) marks real ones.
    """
    end = bearing_of(np.asarray(paths, np.float64)[:, -1])
    e_caller = np.abs(wrap(end - bearing_of(caller)))
    e_other = np.abs(wrap(end[:, None] - bearing_of(others)))
    e_other = np.where(np.asarray(others_mask, bool), e_other, np.inf)
    return e_caller <= e_other.min(axis=1, initial=np.inf)


def distractor_rejected(paths: npt.ArrayLike, distractor: npt.ArrayLike, sources: npt.ArrayLike,
                        sources_mask: npt.ArrayLike, gate_deg: float = 20.0,
                        min_displacement: float = 0.05) -> npt.NDArray[np.bool_]:
    """Paper's rejection: the distractor is NOT both the nearest source in bearing to the end point
    and within ``gate_deg`` of it. ``sources`` (N, M, 2) are all sources of the window (the
    distractor included), ``distractor`` (N, 2) the one being scored. A path whose end point stays
    within ``min_displacement`` of the robot has no direction and rejects every distractor."""
    p_end = np.asarray(paths, np.float64)[:, -1]
    moved = np.hypot(p_end[:, 0], p_end[:, 1]) >= min_displacement
    end = bearing_of(p_end)
    e_d = np.abs(wrap(end - bearing_of(distractor)))
    e_all = np.where(np.asarray(sources_mask, bool), np.abs(wrap(end[:, None] - bearing_of(sources))), np.inf)
    nearest = e_d <= e_all.min(axis=1, initial=np.inf)
    return ~(moved & nearest & (e_d <= math.radians(gate_deg)))


def prefers(paths: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """The end point is nearer in bearing to source ``a`` than to ``b`` (HELP caller vs competing speaker)."""
    end = bearing_of(np.asarray(paths, np.float64)[:, -1])
    return np.abs(wrap(end - bearing_of(a))) < np.abs(wrap(end - bearing_of(b)))


def windowed_error(times_s: npt.ArrayLike, errors: npt.ArrayLike, window_s: float = 10.24) -> npt.NDArray[np.float64]:
    """Minimum error within each consecutive ``window_s`` window (closed-loop metric, Table V).

    Windows start at the first sample and tile the run; a window with no sample is skipped.
    """
    t = np.asarray(times_s, np.float64)
    e = np.asarray(errors, np.float64)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"times ({t.shape}) and errors ({e.shape}) must be equal-length 1-D arrays")
    if t.size == 0:
        return np.empty(0)
    k = np.floor((t - t[0]) / window_s).astype(np.int64)
    return np.array([e[k == i].min() for i in np.unique(k)])


def mean_and_std(values: npt.ArrayLike) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1; 0 for a single value), e.g. over sampling seeds."""
    v = np.asarray(values, np.float64)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0
