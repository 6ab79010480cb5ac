"""Where Table V's mean bearing error comes from: the default planner's plans (and A*'s on the same
trials) split by action (path, stay, rotate, hold), by the robot's distance to the caller when the plan
was made, and by time in the trial.

    python scripts/issue14/error_breakdown.py TRIALS [MODEL [SAMPLER]]
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from acousticdiffusion.closedloop.world import make_scene
from acousticdiffusion.dataset.config import SynthConfig, default_config_path
from acousticdiffusion.eval.baselines import GridBaseline
from acousticdiffusion.eval.closed_loop import TrialConfig, plan_error_deg, run_trial
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.resources import resolve_model, shipped_config
from acousticdiffusion.runtime.candidates import CandidatePlanner
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.scenes.library import get_library


def main() -> None:
    trials = int(sys.argv[1])
    rc = RuntimeConfig.from_toml(shipped_config("robot"))
    model = sys.argv[2] if len(sys.argv) > 2 else rc.runtime.policy
    sampler = sys.argv[3] if len(sys.argv) > 3 else rc.runtime.sampler
    cfg = SynthConfig.from_toml(default_config_path())
    lib = get_library(cfg.library, "val")
    pol = OnnxPolicy(resolve_model(model), threads=2, sampler=sampler)
    everything = {"acousticdiffusion": [], "astar": []}
    for i in range(trials):
        sc = make_scene(cfg, lib, 1000 + i, "female" if i % 2 == 0 else "male", i % 3 == 2)
        caller = sc.by_role("caller")[0]
        planners = {"acousticdiffusion": CandidatePlanner(pol, rc.candidates, robot_radius_m=rc.obstacles.robot_radius_m),
                    "astar": GridBaseline("astar", lambda sc=sc: sc.obstacles)}
        for name, pl in planners.items():
            r = run_trial(sc, lib, cfg, pl, TrialConfig(duration_s=30.0, seed=i))
            for p in r.plans:
                if p.pose is None:
                    continue
                kind = "hold" if p.hold else p.action
                d = math.hypot(caller.x - p.pose[0], caller.y - p.pose[1])
                everything[name].append((kind, d, plan_error_deg(p, (caller.x, caller.y)), p.t))
    for name, rows in everything.items():
        print(name)
        breakdown(rows)


def breakdown(rows: list[tuple[str, float, float, float]]) -> None:
    err = np.array([r[2] for r in rows])
    print(f"{len(rows)} plans, mean error {err.mean():.1f} deg")
    out = {}
    for kind in ("path", "stay", "rotate", "hold"):
        e = np.array([r[2] for r in rows if r[0] == kind])
        if e.size:
            out[kind] = {"plans": int(e.size), "share": e.size / len(rows), "mean_deg": float(e.mean()),
                         "contribution_deg": float(e.sum() / len(rows))}
    for lo, hi in ((0, 1), (1, 2), (2, 4), (4, 99)):
        e = np.array([r[2] for r in rows if lo <= r[1] < hi and r[0] == "path"])
        if e.size:
            out[f"path at {lo}-{hi} m"] = {"plans": int(e.size), "mean_deg": float(e.mean()),
                                           "contribution_deg": float(e.sum() / len(rows))}
    for lo, hi in ((0, 3), (3, 10), (10, 31)):
        e = np.array([r[2] for r in rows if lo <= r[3] < hi])
        if e.size:
            out[f"t {lo}-{hi} s"] = {"plans": int(e.size), "mean_deg": float(e.mean()),
                                     "contribution_deg": float(e.sum() / len(rows))}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
