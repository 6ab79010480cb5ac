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

from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.sampler import Backend, sample_paths

F64 = npt.NDArray[np.float64]


def end_bearings(paths: npt.ArrayLike) -> F64:
    """(..., K, 2) paths -> (...) bearing of the end point from the robot, radians."""
    p = np.asarray(paths, dtype=np.float64)
    return np.arctan2(p[..., -1, 1], p[..., -1, 0])


def signed_deviation(bearing: npt.ArrayLike, target: npt.ArrayLike) -> F64:
    """Bearing minus the target's bearing (target positions (N, 2)), wrapped to (-pi, pi]."""
    t = np.asarray(target, dtype=np.float64)
    return np.angle(np.exp(1j * (np.asarray(bearing, dtype=np.float64) - np.arctan2(t[:, 1], t[:, 0]))))


def circular_mean(angles: npt.ArrayLike, axis: int = 0) -> F64:
    return np.angle(np.exp(1j * np.asarray(angles, dtype=np.float64)).mean(axis=axis))


def seed_spread_deg(angles: npt.ArrayLike) -> float:
    """(S, N) bearings of S draws per window -> mean |draw - circular mean of the draws| in degrees."""
    a = np.asarray(angles, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError(f"seed_spread_deg needs (seeds >= 2, windows) bearings, got shape {a.shape}")
    return float(np.degrees(np.abs(np.angle(np.exp(1j * (a - circular_mean(a)))))).mean())


def _score(dev: F64) -> dict[str, float]:
    err = np.degrees(np.abs(dev))
    return {"bearing_error_deg": float(err.mean()), "within_30deg_pct": float(100.0 * (err <= 30.0).mean())}


def diagnose(backend: Backend, cfg: Any, stats: Any, windows: dict[str, np.ndarray], seeds: list[int],
             batch: int = 64) -> dict[str, Any]:
    if len(seeds) < 2:
        raise ValueError(f"diagnose needs at least two sampling seeds, got {seeds}")
    caller = windows["has_caller"] > 0
    if not caller.any():
        raise ValueError("the split has no caller windows")
    w = {k: v[caller] for k, v in windows.items()}
    inputs = policy_inputs(w)
    pos = w["caller_pos"]
    ends, source = [], None
    for seed in seeds:
        rng = np.random.default_rng(seed)
        out, src = [], []
        for i in range(0, pos.shape[0], batch):
            sl = slice(i, i + batch)
            p, s = sample_paths(backend, cfg, stats, inputs["bev"][sl], inputs["doa"][sl], inputs["ego"][sl],
                                inputs["latent"][sl], rng)
            out.append(p)
            src.append(s)
        ends.append(end_bearings(np.concatenate(out)))
        source = np.concatenate(src)  # deterministic: the same for every seed
    a = np.stack(ends)
    dev_model = np.stack([signed_deviation(x, pos) for x in a])
    dev_expert = signed_deviation(end_bearings(w["target"]), pos)
    assert source is not None
    per_seed = [_score(d) for d in dev_model]
    return {
        "windows_with_caller": int(pos.shape[0]),
        "seeds": list(seeds),
        "sampled": {k: float(np.mean([s[k] for s in per_seed])) for k in per_seed[0]},
        "sampled_per_seed": per_seed,
        "learned_source": _score(signed_deviation(np.arctan2(source[:, 1], source[:, 0]), pos)),
        "circular_mean_of_seeds": _score(signed_deviation(circular_mean(a), pos)),
        "expert": _score(dev_expert),
        "seed_spread_deg": seed_spread_deg(a),
        "deviation_correlation_with_expert": float(np.mean([np.corrcoef(d, dev_expert)[0, 1] for d in dev_model])),
    }
