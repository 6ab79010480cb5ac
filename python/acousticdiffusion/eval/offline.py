"""Offline tables on a validation split: II (human-directed navigation), III (prediction target) and
IV (conditioning ablations), through the ONNX runtime path with three sampling seeds."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from acousticdiffusion.eval.ablation import ABLATIONS, OCCUPANCY_ABLATION
from acousticdiffusion.policy.evaluate import sample_split, table2, table3
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy

log = logging.getLogger(__name__)


def subset(windows: dict[str, np.ndarray], n: int | None) -> dict[str, np.ndarray]:
    """The first ``n`` windows (all when None)."""
    return windows if n is None else {k: v[:n] for k, v in windows.items()}


def offline_tables(policies: dict[str, OnnxPolicy], windows: dict[str, np.ndarray], seeds: list[int],
                   ablate: str | list[str] | None, progress: Any = None) -> dict[str, Any]:
    """Tables II and III for every policy; Table IV for the policy named ``ablate`` (or each of a list:
    the first in ``table4``, the others in ``table4_more``)."""
    out: dict[str, Any] = {"windows": int(windows["bev"].shape[0]), "seeds": seeds, "models": {},
                           "expert": {"table3": table3([windows["target"]], windows),
                                      "table2": table2([windows["target"]], windows)}}
    for name, pol in policies.items():
        samples = [sample_split(pol, pol.cfg, pol.stats, windows, s, sampler=pol.sampler) for s in seeds]
        if progress is not None:
            progress(f"{name}: tables II and III")
        out["models"][name] = {"prediction": pol.cfg.prediction, "step": pol.meta.get("step"), "occupancy": pol.cfg.occupancy,
                               "sampler": pol.sampler.name,
                               "table3": table3(samples, windows), "table2": table2(samples, windows)}
    names = [] if ablate is None else [ablate] if isinstance(ablate, str) else list(ablate)
    tables = [_table4(name, policies[name], windows, seeds, progress) for name in names]
    if tables:
        out["table4"] = tables[0]
        if len(tables) > 1:
            out["table4_more"] = tables[1:]
    return out


def _table4(name: str, pol: OnnxPolicy, windows: dict[str, np.ndarray], seeds: list[int], progress: Any) -> dict[str, Any]:
    t4: dict[str, Any] = {}
    rows = dict(ABLATIONS)
    if pol.cfg.occupancy:
        rows[OCCUPANCY_ABLATION[0]] = OCCUPANCY_ABLATION[1]
    for abl, fn in rows.items():
        w = fn(windows)
        samples = [sample_split(pol, pol.cfg, pol.stats, w, s, sampler=pol.sampler) for s in seeds]
        t3 = table3(samples, windows)
        t4[abl] = {k: t3[k] for k in ("bearing_error_deg", "within_30deg_pct", "roughness_vs_expert")}
        if progress is not None:
            progress(f"{name}: ablation {abl}")
    return {"model": name, "sampler": pol.sampler.name, "rows": t4}
