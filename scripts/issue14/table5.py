"""Table V with the same code as `acousticdiffusion eval` (eval.cli.closed_loop), without the offline tables."""
import dataclasses, json, sys, time, logging
from acousticdiffusion.eval.cli import closed_loop
from acousticdiffusion.eval import plots
from acousticdiffusion.resources import resolve_model
from pathlib import Path
logging.basicConfig(level=logging.INFO)
trials, duration, out, model, blind = int(sys.argv[1]), float(sys.argv[2]), Path(sys.argv[3]), sys.argv[4], sys.argv[5]
t0 = time.time()
t5, res, scenes = closed_loop(resolve_model(model), resolve_model(blind), trials, duration, 2)
out.mkdir(parents=True, exist_ok=True)
figs = {"trajectories": str(plots.trajectories(out / "eval_trajectories.png", scenes, res)),
        "error": str(plots.error_over_time(out / "eval_error.png", res, duration)),
        "consistency": str(plots.consistency(out / "eval_consistency.png", res))}
per = {n: [dataclasses.replace(t, plans=[]).summary() for t in ts] for n, ts in res.items()}
json.dump({"table5": t5, "per_trial": per, "figures": figs, "wall_s": time.time() - t0, "model": model, "blind": blind,
           "trials": trials, "duration_s": duration}, open(out / "table5.json", "w"), indent=1, default=float)
print("DONE", time.time() - t0)
