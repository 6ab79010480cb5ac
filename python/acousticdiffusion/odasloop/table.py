"""Table VI (real ODAS in the loop) from trial results: every scene x seed, runtime vs ODAS-goal."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.odasloop.score import summary_row

COLUMNS = (("final_m", "final (m)"), ("min_m", "min (m)"), ("t1m_s", "to 1 m (s)"), ("heading_deg", "heading err (deg)"),
           ("windowed_deg", "windowed (deg)"), ("caller_tracked", "caller tracked"),
           ("most_active_on_caller", "top track on caller"), ("late_hops", "late hops"), ("odas_restarts", "ODAS restarts"))


def load_results(root: Path) -> list[dict[str, Any]]:
    """Every ``trial.json`` under ``root`` (any depth), sorted by scene, seed, controller."""
    res = [json.loads(p.read_text()) for p in sorted(root.rglob("trial.json"))]
    return sorted(res, key=lambda r: (r["scene"], r["seed"], r["controller"]))


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.2f}" if abs(v) < 10 else f"{v:.1f}"
    return str(v)


def markdown(results: list[dict[str, Any]]) -> str:
    head = "| scene | seed | controller | " + " | ".join(c for _, c in COLUMNS) + " |"
    lines = [head, "|" + "---|" * (3 + len(COLUMNS))]
    for r in results:
        row = summary_row(r)
        cells = [_fmt(row[k]) if not (k == "t1m_s" and row[k] is None) else "never" for k, _ in COLUMNS]
        lines.append(f"| {r['scene']} | {r['seed']} | {r['controller']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


TIE_M = 0.05


def winner(a: dict[str, Any], b: dict[str, Any]) -> str:
    """Of two approaches ("runtime" = a, "odas-goal" = b): the one that ends closer (by more than
    TIE_M); when both end as close, the one that came within 1 m first; else "tie"."""
    d = a["final_distance_m"] - b["final_distance_m"]
    if abs(d) > TIE_M:
        return "runtime" if d < 0 else "odas-goal"
    ta, tb = a["time_to_1m_s"], b["time_to_1m_s"]
    if ta is None and tb is None or ta == tb:
        return "tie"
    if tb is None or (ta is not None and ta < tb):
        return "runtime"
    return "odas-goal"


def comparison(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scene x seed: final distance of the runtime minus the baseline's (negative: runtime closer)."""
    by: dict[tuple[str, int], dict[str, dict[str, Any]]] = {}
    for r in results:
        by.setdefault((r["scene"], r["seed"]), {})[r["controller"]] = r
    out = []
    for (scene, seed), pair in sorted(by.items()):
        if "runtime" in pair and "odas-goal" in pair:
            a, b = pair["runtime"]["approach"], pair["odas-goal"]["approach"]
            out.append({"scene": scene, "seed": seed, "runtime_final_m": a["final_distance_m"],
                        "odas_goal_final_m": b["final_distance_m"],
                        "delta_final_m": a["final_distance_m"] - b["final_distance_m"],
                        "runtime_t1m_s": a["time_to_1m_s"], "odas_goal_t1m_s": b["time_to_1m_s"], "winner": winner(a, b)})
    return out


def totals(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over trials per controller, and the loop's cost."""
    out: dict[str, Any] = {}
    for ctl in sorted({r["controller"] for r in results}):
        rs = [r for r in results if r["controller"] == ctl]
        fin = [r["approach"]["final_distance_m"] for r in rs if r["approach"]]
        out[ctl] = {"trials": len(rs), "mean_final_m": float(np.mean(fin)) if fin else None,
                    "reached_1m": sum(1 for r in rs if r["approach"] and r["approach"]["time_to_1m_s"] is not None),
                    "late_hops": sum(r["pacing"]["late_hops"] for r in rs), "hops": sum(r["pacing"]["hops"] for r in rs),
                    "odas_restarts": sum(r["odas_restarts"] for r in rs),
                    "render_cpu_s_per_audio_s": [round(min(r["render_cpu_s_per_audio_s"] for r in rs), 3),
                                                 round(max(r["render_cpu_s_per_audio_s"] for r in rs), 3)]}
    return out
