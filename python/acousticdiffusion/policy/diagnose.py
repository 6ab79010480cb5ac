"""Where a policy's end-point bearing error comes from (docs/policy.md, "Where the error comes from").

On the caller windows of a split, for several sampling seeds: the error of the sampled end points,
of the learned source estimate (the auxiliary head: what the encoders know about the caller's
position), of the circular mean of the seeds' end points, how far two draws for the same window
spread, and whether the policy deviates from the caller's bearing to the same side as the expert
(the correlation of the signed deviations: near 0 means the expert's deviations cannot be predicted
from what the policy sees).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from acousticdiffusion import metrics as M
from acousticdiffusion.angles import wrap
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.evaluate import sample_split
from acousticdiffusion.policy.sampler import Backend

F64 = npt.NDArray[np.float64]


def end_bearings(paths: npt.ArrayLike) -> F64:
    """(..., K, 2) paths -> (...) bearing of the end point from the robot, radians."""
    return M.bearing_of(np.asarray(paths)[..., -1, :])


def signed_deviation(bearing: npt.ArrayLike, target: npt.ArrayLike) -> F64:
    """Bearing minus the bearing of the target positions (N, 2), wrapped to [-pi, pi]."""
    return wrap(np.asarray(bearing, dtype=np.float64) - M.bearing_of(target))


def circular_mean(angles: npt.ArrayLike, axis: int = 0) -> F64:
    return np.angle(np.exp(1j * np.asarray(angles, dtype=np.float64)).mean(axis=axis))


def seed_spread_deg(angles: npt.ArrayLike) -> float:
    """(S, N) bearings of S draws per window -> mean |draw - circular mean of the draws| in degrees."""
    a = np.asarray(angles, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError(f"seed_spread_deg needs (seeds >= 2, windows) bearings, got shape {a.shape}")
    return float(np.degrees(np.abs(wrap(a - circular_mean(a)))).mean())


def _score(dev: F64) -> dict[str, float]:
    err = np.abs(dev)
    return {"bearing_error_deg": float(np.degrees(err).mean()), "within_30deg_pct": float(100.0 * M.within(err, 30.0).mean())}


def diagnose(backend: Backend, cfg: Any, stats: Any, windows: dict[str, np.ndarray], seeds: list[int]) -> dict[str, Any]:
    if len(seeds) < 2:
        raise ValueError(f"diagnose needs at least two sampling seeds, got {seeds}")
    caller = windows["has_caller"] > 0
    if not caller.any():
        raise ValueError("the split has no caller windows")
    w = {k: v[caller] for k, v in windows.items()}
    pos = w["caller_pos"]
    ends = np.stack([end_bearings(sample_split(backend, cfg, stats, w, seed)) for seed in seeds])  # (S, N)
    ins = policy_inputs(w, cfg.occupancy)
    _, source = backend.condition(ins["bev"], ins["doa"], stats.normalize_ego(ins["ego"]), ins["latent"])  # no noise
    dev_model = np.stack([signed_deviation(e, pos) for e in ends])
    dev_expert = signed_deviation(end_bearings(w["target"]), pos)
    per_seed = [_score(d) for d in dev_model]
    return {
        "windows_with_caller": int(pos.shape[0]),
        "seeds": list(seeds),
        "sampled": {k: float(np.mean([s[k] for s in per_seed])) for k in per_seed[0]},
        "sampled_per_seed": per_seed,
        "learned_source": _score(signed_deviation(M.bearing_of(source), pos)),
        "circular_mean_of_seeds": _score(signed_deviation(circular_mean(ends), pos)),
        "expert": _score(dev_expert),
        "seed_spread_deg": seed_spread_deg(ends),
        "deviation_correlation_with_expert": float(np.mean([np.corrcoef(d, dev_expert)[0, 1] for d in dev_model])),
    }
