"""Figures of a runtime run: the published headings against the caller over time, and the belief
with the paths. matplotlib (the ``viz`` extra) is imported only here."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.runtime.core import Plan
from acousticdiffusion.runtime.replay import BearingFn
from acousticdiffusion.windows import layout as L


def plot_replay(plans: Sequence[Plan], bev: np.ndarray | None, truth: BearingFn | None, out: str | Path,
                title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.4, 1]})
    good = [p for p in plans if not p.hold and p.t is not None]
    ts = np.array([p.t for p in good])
    hd = np.array([math.degrees(p.heading) if p.heading is not None else np.nan for p in good])
    ax.plot(ts, hd, "o-", color="tab:blue", ms=4, label="published path heading")
    moved = [math.degrees(math.atan2(p.path[-1, 1], p.path[-1, 0])) for p in good if p.heading is None and p.path.shape[0]]
    still = [p.t for p in good if p.heading is None and p.path.shape[0]]
    if still:
        ax.plot(still, moved, "x", color="tab:gray", label="path shorter than 5 cm")
    holds = [p.t for p in plans if p.hold and p.t is not None]
    for t in holds:
        ax.axvline(t, color="tab:red", alpha=0.3, lw=1)
    if truth is not None and ts.size:
        tt = np.linspace(0.0, ts.max(), 400)
        tb = np.array([truth(t) for t in tt], dtype=float)
        ax.plot(tt, np.degrees(tb), "g-", lw=2, alpha=0.7, label="caller (truth)")
    ax.set_xlabel("ODAS time (s)")
    ax.set_ylabel("bearing, robot frame (deg)")
    ax.set_ylim(-180, 180)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title or "runtime replay")
    ax.grid(alpha=0.3)
    e = L.BEV_SIZE * L.BEV_RESOLUTION / 2
    if bev is not None:
        ax2.imshow(bev[1], origin="lower", extent=(-e, e, -e, e), cmap="magma", vmin=-1.0, vmax=0.0)
    for p in good[-5:]:
        ax2.plot(p.path[:, 0], p.path[:, 1], "-", color="tab:cyan", alpha=0.5)
    if good:
        ax2.plot(good[-1].path[:, 0], good[-1].path[:, 1], "-", color="w", lw=2, label="last path")
        if good[-1].source:
            ax2.plot(*good[-1].source, "c*", ms=12, label="learned source estimate")
        if good[-1].field:
            ax2.plot(good[-1].field.x, good[-1].field.y, "wx", ms=10, mew=2, label="field centroid")
    if truth is not None and good:
        b = truth(good[-1].t)  # type: ignore[arg-type]
        if b is not None:
            ax2.plot([0, 6 * math.cos(b)], [0, 6 * math.sin(b)], "g--", lw=1.5, label="caller bearing")
    ax2.plot(0, 0, "c^", ms=9)
    ax2.set_xlim(-e, e)
    ax2.set_ylim(-e, e)
    ax2.set_title("attract belief (last plan's window) and paths, robot frame")
    ax2.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    path = atomic.save_figure(fig, out, dpi=110)
    plt.close(fig)
    return path
