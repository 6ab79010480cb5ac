"""Table V's default planner with the one-step student against the same planner with its DDIM-16 teacher,
on more trials than eval's 20 (issue 15 note): the same scenes as `acousticdiffusion eval` (trial i uses
scene seed 1000 + i, so trials 0-19 are eval's own and must reproduce its numbers), paired statistics.

    python scripts/issue15/closed_loop_samplers.py --trials 40 --out runs/issue15_closed_loop.json
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.closedloop.world import make_scene
from acousticdiffusion.dataset.config import SynthConfig, default_config_path
from acousticdiffusion.eval.closed_loop import TrialConfig, run_trial
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.resources import resolve_model, shipped_config
from acousticdiffusion.runtime.candidates import CandidatePlanner
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.scenes.library import get_library


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", default="runs/issue15_closed_loop.json")
    args = ap.parse_args()
    cfg = SynthConfig.from_toml(default_config_path())
    lib = get_library(cfg.library, "val")
    rc = RuntimeConfig.from_toml(shipped_config("robot"))
    folder = resolve_model(rc.runtime.policy)
    pols = {s: OnnxPolicy(folder, threads=2, sampler=s) for s in ("onestep", "ddim16")}
    rows: dict[str, list[dict]] = {s: [] for s in pols}
    for i in range(args.trials):
        sc = make_scene(cfg, lib, 1000 + i, "female" if i % 2 == 0 else "male", i % 3 == 2)
        for s, pol in pols.items():
            pl = CandidatePlanner(pol, rc.candidates, robot_radius_m=rc.obstacles.robot_radius_m)
            t = run_trial(sc, lib, cfg, pl, TrialConfig(duration_s=args.duration, seed=i))
            rows[s].append({"final_distance_m": t.final_distance_m, "mean_error_deg": float(np.mean(t.errors_deg)),
                            "time_to_1m_s": t.summary().get("time_to_1m_s")})
        print(i, {s: round(rows[s][-1]["final_distance_m"], 2) for s in rows}, flush=True)

    def stats(n: int) -> dict:
        a = np.array([r["final_distance_m"] for r in rows["onestep"][:n]])
        b = np.array([r["final_distance_m"] for r in rows["ddim16"][:n]])
        d = a - b
        reached = {s: int(sum(1 for r in rows[s][:n] if r["time_to_1m_s"] is not None
                              and not math.isnan(r["time_to_1m_s"]))) for s in rows}
        return {"trials": n, "onestep_final_mean_m": float(a.mean()), "ddim16_final_mean_m": float(b.mean()),
                "difference_mean_m": float(d.mean()), "difference_sem_m": float(d.std(ddof=1) / math.sqrt(n)),
                "difference_median_m": float(np.median(d)), "reached_1m": reached,
                "onestep_mean_error_deg": float(np.mean([r["mean_error_deg"] for r in rows["onestep"][:n]])),
                "ddim16_mean_error_deg": float(np.mean([r["mean_error_deg"] for r in rows["ddim16"][:n]]))}

    out = {"first_20": stats(min(20, args.trials)), "all": stats(args.trials), "per_trial": rows}
    atomic.write_json(args.out, out)
    print(json.dumps({k: out[k] for k in ("first_20", "all")}, indent=1))


if __name__ == "__main__":
    main()
