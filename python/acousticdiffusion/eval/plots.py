"""Figures of ``acousticdiffusion eval``: closed-loop trajectories over the belief, bearing error over
time and error histograms per planner (matplotlib, the ``viz`` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.eval.closed_loop import TrialResult
from acousticdiffusion.scenes.scene import Scene
from acousticdiffusion.closedloop.follower import to_odom
from acousticdiffusion.windows import layout as L

COLORS = {"acousticdiffusion": "tab:blue", "ad_ddim": "tab:cyan", "ad_paper": "tab:purple", "astar": "tab:orange", "rrtstar": "tab:green"}
ROLE_COLORS = {"caller": "tab:green", "competing": "tab:orange", "distractor": "tab:red"}


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def trajectories(path: Path, scenes: list[Scene], results: dict[str, list[TrialResult]], n: int = 3) -> Path:
    plt = _plt()
    n = min(n, len(scenes))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 5.2), squeeze=False)
    for i in range(n):
        ax = axes[0, i]
        sc = scenes[i]
        ad = results["acousticdiffusion"][i] if "acousticdiffusion" in results else None
        if ad is not None and ad.last_bev is not None and ad.last_pose is not None:
            c = (np.arange(L.BEV_SIZE) + 0.5 - L.BEV_SIZE / 2) * L.BEV_RESOLUTION
            gx, gy = np.meshgrid(c, c)
            w = to_odom(ad.last_pose, np.stack([gx.ravel(), gy.ravel()], axis=1))
            wx, wy = w[:, 0].reshape(gx.shape), w[:, 1].reshape(gx.shape)
            ax.pcolormesh(wx, wy, ad.last_bev[1], cmap="magma", vmin=-1.0, vmax=0.0, shading="nearest", edgecolors="none", linewidth=0, antialiased=False, rasterized=True)
        for o in sc.obstacles:
            ax.add_patch(plt.Circle((o.x, o.y), o.radius, color="0.55"))
        for s in sc.sources:
            ax.plot(s.x, s.y, "*", ms=15, color=ROLE_COLORS.get(s.role, "k"), mec="w", label=f"{s.role}: {s.cls}")
        for name, trials in results.items():
            t = trials[i]
            ax.plot(t.poses[:, 1], t.poses[:, 2], "-", lw=2, color=COLORS.get(name, "k"), label=name)
        ax.plot(sc.start[0], sc.start[1], "k^", ms=9)
        xs = [s.x for s in sc.sources] + [sc.start[0]]
        ys = [s.y for s in sc.sources] + [sc.start[1]]
        ax.set_xlim(min(xs) - 1.5, max(xs) + 1.5)
        ax.set_ylim(min(ys) - 1.5, max(ys) + 1.5)
        ax.set_aspect("equal")
        ax.set_title(f"trial {i} (scene {sc.index}); belief: AD's last window", fontsize=9)
        handles, labels = ax.get_legend_handles_labels()
        seen = dict(zip(labels, handles))
        ax.legend(seen.values(), seen.keys(), fontsize=6, loc="best")
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
    return out


def error_over_time(path: Path, results: dict[str, list[TrialResult]], duration_s: float) -> Path:
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
    edges = np.arange(0.0, duration_s + 1.0, 1.0)
    for name, trials in results.items():
        t = np.concatenate([tr.times - tr.times[0] for tr in trials if tr.times.size])
        e = np.concatenate([tr.errors_deg for tr in trials if tr.times.size])
        idx = np.digitize(t, edges) - 1
        m = np.array([e[idx == k].mean() if np.any(idx == k) else np.nan for k in range(len(edges) - 1)])
        ax.plot(edges[:-1] + 0.5, m, "-o", ms=3, color=COLORS.get(name, "k"), label=name)
        ax2.hist(e, bins=np.arange(0, 181, 10), histtype="step", lw=2, density=True, color=COLORS.get(name, "k"), label=name)
    ax.set_xlabel("time since the first plan (s)")
    ax.set_ylabel("mean bearing error over trials (deg)")
    ax.set_ylim(0, 180)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("closed loop: bearing error over time")
    ax2.set_xlabel("bearing error of a plan (deg)")
    ax2.set_ylabel("density")
    ax2.set_title("closed loop: error histogram")
    ax2.legend()
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
    return out


def consistency(path: Path, results: dict[str, list[TrialResult]]) -> Path:
    """CDF of the change of end-point bearing (odom frame) between successive plans, per policy planner."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name in ("acousticdiffusion", "ad_ddim", "ad_paper"):
        if name not in results:
            continue
        ch = np.sort(np.concatenate([t.bearing_changes for t in results[name]] or [np.zeros(0)]))
        if ch.size:
            ax.plot(ch, np.arange(1, ch.size + 1) / ch.size, lw=2, color=COLORS[name],
                    label=f"{name}: median {np.median(ch):.1f} deg")
    ax.axvline(10.0, color="k", ls=":", lw=1, label="bar: median <= 10 deg")
    ax.set_xlim(0, 90)
    ax.set_xlabel("change of end-point bearing between successive plans (deg)")
    ax.set_ylabel("share of successive plan pairs")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("closed loop: plan-to-plan consistency")
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
    return out
