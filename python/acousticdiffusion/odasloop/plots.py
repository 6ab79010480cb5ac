"""The per-trial figure: room and trajectory, heading error, distance, ODAS tracks against the truth."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.angles import wrap

ROLE_COLORS = {"caller": "tab:green", "competing": "tab:orange", "distractor": "tab:red"}


def plot_trial(result: dict[str, Any], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from acousticdiffusion.closedloop.follower import to_odom

    poses = np.asarray(result["poses"], dtype=np.float64)
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    ax = axes[0, 0]
    lx, ly = result["room"]["size_m"][:2]
    ax.add_patch(plt.Rectangle((0, 0), lx, ly, fill=False, lw=2, color="k"))
    for s in result["sources"]:
        x, y = s["position_m"][:2]
        ax.plot(x, y, "*", ms=16, color=ROLE_COLORS.get(s["role"], "k"), mec="k", label=f"{s['name']} ({s['cls']})")
    for p in result.get("published", []):
        if p["type"] == "path" and p["path"]:
            q = to_odom(tuple(p["anchor"]), p["path"])
            ax.plot(q[:, 0], q[:, 1], "-", color="tab:cyan", alpha=0.35, lw=1)
    ax.plot(poses[:, 1], poses[:, 2], "-", color="tab:blue", lw=2.5, label="driven")
    ax.plot(poses[0, 1], poses[0, 2], "b^", ms=10, label="start")
    ax.set_xlim(-0.3, lx + 0.3)
    ax.set_ylim(-0.3, ly + 0.3)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{result['scene']} seed {result['seed']}: {result['controller']} "
                 f"(RT60 {result['room']['rt60_s']} s, {result['pace']})", fontsize=10)
    t = poses[:, 0]
    if result.get("heading_error_deg") is not None:
        axes[0, 1].plot(t, result["heading_error_deg"], color="tab:purple")
        axes[0, 1].set_ylim(0, 180)
    axes[0, 1].set_xlabel("time (s)")
    axes[0, 1].set_ylabel("heading error to the caller (deg)")
    axes[0, 1].grid(alpha=0.3)
    caller = next((s for s in result["sources"] if s["role"] == "caller"), None)
    if caller is not None:
        d = np.hypot(poses[:, 1] - caller["position_m"][0], poses[:, 2] - caller["position_m"][1])
        axes[1, 0].plot(t, d, color="tab:green")
        axes[1, 0].axhline(1.0, color="0.5", ls="--", lw=1)
    axes[1, 0].set_xlabel("time (s)")
    axes[1, 0].set_ylabel("distance to the caller (m)")
    axes[1, 0].grid(alpha=0.3)
    ax = axes[1, 1]
    tr = result.get("truth_azimuth_deg") or {}
    yaw = result.get("array_yaw_deg", 0.0)
    to_base = lambda a: wrap(np.asarray(a, dtype=np.float64) + yaw, 360.0)  # noqa: E731
    for s in result["sources"]:
        if s["name"] in tr:
            ax.plot(tr["t"], to_base(tr[s["name"]]), ".", ms=2, color=ROLE_COLORS.get(s["role"], "k"), label=f"truth: {s['name']}")
    pts = np.asarray(result.get("odas_track_points") or np.zeros((0, 3)), dtype=np.float64).reshape(-1, 3)
    if pts.size:
        ax.scatter(pts[:, 0], to_base(pts[:, 1]), s=3, c=pts[:, 2] % 10, cmap="tab10", label="ODAS live tracks")
    ax.set_ylim(-180, 180)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("azimuth in base_link (deg)")
    ax.legend(fontsize=7, loc="upper right", markerscale=3)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=90)
    plt.close(fig)
    return out
