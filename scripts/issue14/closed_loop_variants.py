"""Closed-loop comparison of planner variants on the same scenes (issue 14 measurements)."""
import dataclasses, json, sys, time, logging
import numpy as np
from acousticdiffusion.dataset.config import SynthConfig, default_config_path
from acousticdiffusion.eval.closed_loop import TrialConfig, run_trial, table5
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.runtime.planner import PolicyPlanner
from acousticdiffusion.runtime.candidates import CandidateConfig, CandidatePlanner
from acousticdiffusion.scenes.library import get_library
from acousticdiffusion.closedloop.world import make_scene
from acousticdiffusion.resources import resolve_model

logging.basicConfig(level=logging.WARNING)
trials = int(sys.argv[1]); duration = float(sys.argv[2]); out = sys.argv[3]; variants = sys.argv[4].split(",")
model = sys.argv[5] if len(sys.argv) > 5 else "policy"
sampler = sys.argv[6] if len(sys.argv) > 6 else None  # e.g. "onestep" (the runtime's default); None: the model's DDIM
cfg = SynthConfig.from_toml(default_config_path())
lib = get_library(cfg.library, "val")
pol = OnnxPolicy(resolve_model(model), threads=2, sampler=sampler)
from acousticdiffusion.resources import shipped_config
from acousticdiffusion.runtime.config import RuntimeConfig
RC = RuntimeConfig.from_toml(shipped_config("robot")).candidates  # the shipped [candidates]
V = {
 "paper": lambda: PolicyPlanner(pol),
 "k1": lambda: CandidatePlanner(pol, CandidateConfig(k=1, consistency_weight=0, confident_min=9)),
 "k8": lambda: CandidatePlanner(pol, CandidateConfig(k=8, consistency_weight=0, confident_min=9)),
 "k8c": lambda: CandidatePlanner(pol, CandidateConfig(k=8, confident_min=9)),
 "k8cs": lambda: CandidatePlanner(pol, CandidateConfig(k=8)),
 "k8cw": lambda: CandidatePlanner(pol, CandidateConfig(k=8, warm_start=True, confident_min=9)),
 "k8ci": lambda: CandidatePlanner(pol, CandidateConfig(k=8, inpaint_prefix=7, confident_min=9)),
 "k16c": lambda: CandidatePlanner(pol, CandidateConfig(k=16, confident_min=9)),
 "k8c2": lambda: CandidatePlanner(pol, CandidateConfig(k=8, consistency_weight=2.0, confident_min=9)),
 "default": lambda: CandidatePlanner(pol, CandidateConfig()),
 "k4w": lambda: CandidatePlanner(pol, CandidateConfig(warm_start=True)),
 "k4w0": lambda: CandidatePlanner(pol, CandidateConfig(warm_start=True, consistency_weight=0.0)),
 "k1w": lambda: CandidatePlanner(pol, CandidateConfig(k=1, consistency_weight=0, warm_start=True, confident_min=9)),
 "rt": lambda: CandidatePlanner(pol, RC),
 "rtn": lambda: CandidatePlanner(pol, dataclasses.replace(RC, carry_noise=True)),
 "rtn0": lambda: CandidatePlanner(pol, dataclasses.replace(RC, carry_noise=True, consistency_weight=0.0)),
 "rtn2": lambda: CandidatePlanner(pol, dataclasses.replace(RC, carry_noise=True, consistency_weight=2.0)),
 "rtkp0": lambda: CandidatePlanner(pol, dataclasses.replace(RC, keep_previous=False, consistency_weight=0.5)),
 "rtkp": lambda: CandidatePlanner(pol, dataclasses.replace(RC, keep_previous=True, consistency_weight=0.5)),
 "rtkp2": lambda: CandidatePlanner(pol, dataclasses.replace(RC, keep_previous=True, consistency_weight=0.25)),
 "rtc2": lambda: CandidatePlanner(pol, dataclasses.replace(RC, consistency_weight=2.0)),
 "rtk0": lambda: CandidatePlanner(pol, dataclasses.replace(RC, silent_keep_s=0.0)),
 "rtt0": lambda: CandidatePlanner(pol, dataclasses.replace(RC, target_weight=0.0)),
 "rtk4": lambda: CandidatePlanner(pol, dataclasses.replace(RC, k=4, target_weight=0.0, silent_keep_s=0.0)),
 "rtf45": lambda: CandidatePlanner(pol, dataclasses.replace(RC, turn_first_deg=45.0)),
 "rtf60": lambda: CandidatePlanner(pol, dataclasses.replace(RC, turn_first_deg=60.0)),
 "rtf90": lambda: CandidatePlanner(pol, dataclasses.replace(RC, turn_first_deg=90.0)),
 "rtf120": lambda: CandidatePlanner(pol, dataclasses.replace(RC, turn_first_deg=120.0)),
 "k1i": lambda: CandidatePlanner(pol, CandidateConfig(k=1, consistency_weight=0, inpaint_prefix=7, confident_min=9)),
}
res = {v: [] for v in variants}
t0 = time.time()
for i in range(trials):
    sc = make_scene(cfg, lib, 1000 + i, "female" if i % 2 == 0 else "male", i % 3 == 2)
    for v in variants:
        pl = V[v]()
        r = run_trial(sc, lib, cfg, pl, TrialConfig(duration_s=duration, seed=i))
        res[v].append(r)
    print(i, {v: round(res[v][-1].final_distance_m, 2) for v in variants}, round(time.time() - t0), flush=True)
t5 = table5(res)
for v in variants:
    t5[v]["time_to_1m_mean_s"] = float(np.nanmean([r.time_to_1m_s for r in res[v]]))
    t5[v]["reached_1m"] = int(sum(np.isfinite(r.time_to_1m_s) for r in res[v]))
    t5[v]["actions"] = {a: int(sum(r.summary()["actions"][a] for r in res[v])) for a in ("path", "stay", "rotate")}
json.dump(t5, open(out, "w"), indent=1)
keys = ["mean_error_deg", "windowed_error_deg", "final_distance_mean_m", "final_distance_median_m", "pressed_pct", "bearing_change_median_deg", "compute_mean_ms", "time_to_1m_mean_s", "reached_1m"]
print("variant " + " ".join(keys))
for v in variants:
    print(v, " ".join(f"{t5[v][k]:.2f}" for k in keys), t5[v]["actions"])
