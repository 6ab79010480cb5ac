"""Offline evaluation on a validation split: the paper's Tables II and III (DESIGN.md section 9).

``sample_split`` draws one trajectory per window for a sampling seed (no ODAS steering, as in the
paper's ablations); the table functions score a list of per-seed samples and report mean and
sample standard deviation over seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from acousticdiffusion import metrics as M
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.sampler import Backend, SamplerSpec, sample_paths
from acousticdiffusion.windows import layout as L


def sample_split(backend: Backend, cfg: Any, stats: Any, windows: dict[str, np.ndarray], seed: int,
                 batch: int = 64, sampler: SamplerSpec | None = None) -> np.ndarray:
    """(N, horizon, 2) sampled paths for every window, one seed (``sampler``: default the config's DDIM)."""
    inputs = policy_inputs(windows, cfg.occupancy)
    rng = np.random.default_rng(seed)
    out = []
    for i in range(0, inputs["bev"].shape[0], batch):
        sl = slice(i, i + batch)
        paths, _ = sample_paths(backend, cfg, stats, inputs["bev"][sl], inputs["doa"][sl], inputs["ego"][sl],
                                inputs["latent"][sl], rng, sampler=sampler)
        out.append(paths)
    return np.concatenate(out)


def _others(windows: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Positions and masks of every non-caller source: competing speaker then distractors."""
    pos = np.concatenate([windows["competing_pos"][:, None], windows["distractor_pos"]], axis=1)
    mask = np.concatenate([windows["has_competing"][:, None] > 0, windows["distractor_class"] > 0], axis=1)
    return pos, mask


def _summary(per_seed: list[float], scale: float = 1.0) -> dict[str, float]:
    m, s = M.mean_and_std(np.asarray(per_seed) * scale)
    return {"mean": m, "std": s}


def table3(samples: list[np.ndarray], windows: dict[str, np.ndarray], traj_windows: int = 256) -> dict[str, Any]:
    """Bearing error, caller-directed, within 30 deg (caller windows); ADE, FDE, roughness / expert
    (the first ``traj_windows`` windows, as the paper's 256)."""
    caller = windows["has_caller"] > 0
    others, omask = _others(windows)
    expert = windows["target"]
    k = min(traj_windows, expert.shape[0])
    rows: dict[str, list[float]] = {k_: [] for k_ in ("bearing_deg", "caller_directed", "within_30", "ade", "fde", "rough")}
    for paths in samples:
        err = M.endpoint_bearing_error(paths[caller], windows["caller_pos"][caller])
        rows["bearing_deg"].append(float(np.degrees(err).mean()))
        rows["caller_directed"].append(float(M.caller_directed(paths[caller], windows["caller_pos"][caller],
                                                               others[caller], omask[caller]).mean()))
        rows["within_30"].append(float(M.within(err, 30.0).mean()))
        rows["ade"].append(float(M.ade(paths[:k], expert[:k]).mean()))
        rows["fde"].append(float(M.fde(paths[:k], expert[:k]).mean()))
        rows["rough"].append(float(M.roughness(paths[:k]).mean() / max(M.roughness(expert[:k]).mean(), 1e-12)))
    return {
        "windows_with_caller": int(caller.sum()),
        "bearing_error_deg": _summary(rows["bearing_deg"]),
        "caller_directed_pct": _summary(rows["caller_directed"], 100.0),
        "within_30deg_pct": _summary(rows["within_30"], 100.0),
        "ade_m": _summary(rows["ade"]),
        "fde_m": _summary(rows["fde"]),
        "roughness_vs_expert": _summary(rows["rough"]),
        "traj_windows": k,
    }


def table2(samples: list[np.ndarray], windows: dict[str, np.ndarray]) -> dict[str, Any]:
    """Caller alignment within 45 deg by voice, distractor rejection by class, HELP vs competing,
    no-caller displacement."""
    caller = windows["has_caller"] > 0
    voice = windows["caller_voice"]
    out: dict[str, Any] = {"alignment_45deg_pct": {}, "rejection_pct": {}}
    for name, code in (("female", L.VOICE_FEMALE), ("male", L.VOICE_MALE)):
        sel = caller & (voice == code)
        vals = [float(M.within(M.endpoint_bearing_error(p[sel], windows["caller_pos"][sel]), 45.0).mean())
                for p in samples] if sel.any() else []
        out["alignment_45deg_pct"][name] = {"n": int(sel.sum()), **(_summary(vals, 100.0) if vals else {})}
    # every source of each window (caller, competing, distractors) for the "nearest" test
    others, omask = _others(windows)
    sources = np.concatenate([windows["caller_pos"][:, None], others], axis=1)
    smask = np.concatenate([caller[:, None], omask], axis=1)
    for ci, cname in enumerate(L.DISTRACTOR_CLASSES, start=1):
        rates: list[float] = []
        n = 0
        for p in samples:
            hits = []
            for slot in range(windows["distractor_class"].shape[1]):
                sel = windows["distractor_class"][:, slot] == ci
                if sel.any():
                    hits.append(M.distractor_rejected(p[sel], windows["distractor_pos"][sel, slot],
                                                      sources[sel], smask[sel]))
            if hits:
                h = np.concatenate(hits)
                n = int(h.size)
                rates.append(float(h.mean()))
        out["rejection_pct"][cname] = {"n": n, **(_summary(rates, 100.0) if rates else {})}
    comp = caller & (windows["has_competing"] > 0)
    pref = [float(M.prefers(p[comp], windows["caller_pos"][comp], windows["competing_pos"][comp]).mean())
            for p in samples] if comp.any() else []
    out["help_vs_competing_pct"] = {"n": int(comp.sum()), **(_summary(pref, 100.0) if pref else {})}
    none = ~caller
    if none.any():
        med = [float(np.median(M.displacement(p[none]))) for p in samples]
        still = [float((M.displacement(p[none]) <= 0.05).mean()) for p in samples]
        exp_med = float(np.median(M.displacement(windows["target"][none])))
        out["no_caller"] = {"n": int(none.sum()), "median_displacement_m": _summary(med),
                            "within_0.05m_pct": _summary(still, 100.0), "expert_median_displacement_m": exp_med}
    return out


