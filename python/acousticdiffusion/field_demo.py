"""``acousticdiffusion field-demo``: the belief field alone (the end-to-end demo is ``demo``).

Scenario: a robot drives sideways past a static caller while noisy bearings are folded into
the belief field at 10 Hz. It prints the centroid error per second and writes a report folder
with a PNG of the belief, the true source and the robot path.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
from pathlib import Path

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.field import ATTRACT, FieldConfig

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class SidewaysScenario:
    """A robot at the origin heading +x drives sideways (+y) past a caller ahead of it."""

    caller_distance_m: float = 4.0
    travel_m: float = 3.0
    speed_m_s: float = 0.3
    rate_hz: float = 10.0
    bearing_noise_deg: float = 3.0
    seed: int = 0

    def validate(self) -> None:
        for name in ("caller_distance_m", "travel_m", "speed_m_s", "rate_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"`{name}` = {getattr(self, name)} must be > 0")
        if not self.bearing_noise_deg > 0:
            raise ValueError(f"`bearing_noise_deg` = {self.bearing_noise_deg} must be > 0")


@dataclasses.dataclass
class DemoResult:
    times: np.ndarray
    """Seconds since start, one per tick."""
    poses: np.ndarray
    """(T, 3) robot poses (x, y, yaw) in the odometry frame."""
    centroids: np.ndarray
    """(T, 2) attract centroid in the odometry frame."""
    spreads: np.ndarray
    """(T,) sqrt of the largest posterior covariance eigenvalue, metres."""
    errors: np.ndarray
    """(T,) centroid distance to the caller, metres."""
    caller: tuple[float, float]
    view: np.ndarray
    """Final robot-centric attract log-odds (N, N)."""
    extent_m: float


def run_sideways(scn: SidewaysScenario, cfg: FieldConfig) -> DemoResult:
    """Simulate the scenario with the compiled field; deterministic for a seed."""
    scn.validate()
    rng = np.random.default_rng(scn.seed)
    field = cfg.build()
    dt = 1.0 / scn.rate_hz
    steps = int(round(scn.travel_m / (scn.speed_m_s * dt)))
    sigma = math.radians(scn.bearing_noise_deg)
    kappa = 1.0 / sigma**2  # von Mises concentration of Gaussian noise sigma
    caller = (scn.caller_distance_m, scn.travel_m / 2.0)
    times, poses, cents, spreads, errs = [], [], [], [], []
    for k in range(steps + 1):
        x, y, yaw = field.pose
        true = math.atan2(caller[1] - y, caller[0] - x) - yaw
        theta = true + rng.normal(0.0, sigma)
        field.observe([theta], [kappa], [ATTRACT])
        r = field.readouts()[ATTRACT]
        c, s = math.cos(yaw), math.sin(yaw)
        cx, cy = r.centroid
        wx, wy = x + c * cx - s * cy, y + s * cx + c * cy
        cov = np.array(r.covariance)
        times.append(k * dt)
        poses.append((x, y, yaw))
        cents.append((wx, wy))
        spreads.append(float(np.sqrt(np.linalg.eigvalsh(cov).max())))
        errs.append(math.hypot(wx - caller[0], wy - caller[1]))
        if k < steps:
            field.predict(0.0, scn.speed_m_s * dt, 0.0, dt)
    view = np.array(field.view()[ATTRACT])
    return DemoResult(np.array(times), np.array(poses), np.array(cents), np.array(spreads),
                      np.array(errs), caller, view, cfg.extent_m)


def plot_sideways(res: DemoResult, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, yaw = res.poses[-1]
    c, s = math.cos(yaw), math.sin(yaw)

    def to_robot(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dx, dy = px - x, py - y
        return c * dx + s * dy, -s * dx + c * dy

    rel = np.clip(res.view - res.view.max(), -25.0, 0.0)  # log posterior up to a constant
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.8), gridspec_kw={"width_ratios": [1.1, 1]})
    e = res.extent_m
    im = ax.imshow(rel, origin="lower", extent=(-e, e, -e, e), cmap="magma", vmin=-25.0, vmax=0.0)
    fig.colorbar(im, ax=ax, label="attract log posterior (relative to peak)")
    px, py = to_robot(res.poses[:, 0], res.poses[:, 1])
    ax.plot(px, py, "c-", lw=2, label="robot path")
    ax.plot(0, 0, "c^", ms=9, label="robot (final)")
    sx, sy = to_robot(np.array([res.caller[0]]), np.array([res.caller[1]]))
    ax.plot(sx, sy, "g*", ms=16, mec="w", label="true caller")
    cx, cy = to_robot(res.centroids[-1:, 0], res.centroids[-1:, 1])
    ax.plot(cx, cy, "wx", ms=10, mew=2, label="field centroid")
    ax.set_xlim(-2, e)
    ax.set_ylim(-e / 2, e / 2)
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y left (m)")
    ax.set_title("Belief at the final pose (robot frame)")
    ax.legend(loc="lower left", fontsize=8)
    lateral = res.poses[:, 1] - res.poses[0, 1]
    ax2.plot(lateral, res.errors, label="centroid error")
    ax2.plot(lateral, res.spreads, "--", label="posterior spread (1 sd, major axis)")
    ax2.axhline(0.5, color="grey", lw=0.8, ls=":")
    ax2.set_xlabel("sideways travel (m)")
    ax2.set_ylabel("metres")
    ax2.set_yscale("log")
    ax2.set_title("Triangulation from parallax")
    ax2.legend()
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/field-demo"), help="report folder (default: runs/field-demo)")
    parser.add_argument("--config", type=Path, help="TOML file with a [field] table (default: built-in)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise-deg", type=float, default=3.0, help="bearing noise, degrees (default 3)")
    parser.add_argument("--distance", type=float, default=4.0, help="caller distance ahead, m (default 4)")
    parser.add_argument("--travel", type=float, default=3.0, help="sideways travel, m (default 3)")


def run(args: argparse.Namespace) -> int:
    cfg = FieldConfig.from_toml(args.config) if args.config else FieldConfig()
    scn = SidewaysScenario(caller_distance_m=args.distance, travel_m=args.travel,
                           bearing_noise_deg=args.noise_deg, seed=args.seed)
    res = run_sideways(scn, cfg)
    print(f"Robot drives {scn.travel_m:.1f} m sideways past a caller {scn.caller_distance_m:.1f} m ahead; "
          f"bearings with {scn.bearing_noise_deg:.1f} deg noise at {scn.rate_hz:.0f} Hz.")
    print(f"{'t (s)':>6} {'moved (m)':>10} {'error (m)':>10} {'spread (m)':>11}")
    rows = []
    per_second = int(round(scn.rate_hz))
    for k in range(0, len(res.times), per_second):
        moved = res.poses[k, 1] - res.poses[0, 1]
        rows.append({"t_s": float(res.times[k]), "moved_m": float(moved),
                     "error_m": float(res.errors[k]), "spread_m": float(res.spreads[k])})
        print(f"{res.times[k]:6.1f} {moved:10.2f} {res.errors[k]:10.3f} {res.spreads[k]:11.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    png = plot_sideways(res, args.out / "belief.png")
    moved = res.poses[:, 1] - res.poses[0, 1]
    after2 = res.errors[moved >= 2.0 - 1e-9]
    summary = {
        "scenario": dataclasses.asdict(scn),
        "field": dataclasses.asdict(cfg),
        "per_second": rows,
        "final_error_m": float(res.errors[-1]),
        "max_error_after_2m_m": float(after2.max()) if after2.size else None,
    }
    atomic.write_json(args.out / "metrics.json", summary)
    lines = ["# AcousticDiffusion demo: triangulating a caller from parallax", "",
             f"![belief]({png.name})", "", "| t (s) | moved (m) | error (m) | spread (m) |", "|---|---|---|---|"]
    lines += [f"| {r['t_s']:.1f} | {r['moved_m']:.2f} | {r['error_m']:.3f} | {r['spread_m']:.3f} |" for r in rows]
    atomic.write_text(args.out / "report.md", "\n".join(lines) + "\n")
    print(f"final centroid error {res.errors[-1]:.3f} m; report written to {args.out}/ (report.md, belief.png, metrics.json)")
    return 0
