"""``docs/results.md`` from the numbers of ``acousticdiffusion eval`` (every table with the paper beside ours)."""

from __future__ import annotations

from typing import Any

from acousticdiffusion.eval.ablation import PAPER_T4
from acousticdiffusion.eval.closed_loop import PAPER_T5
from acousticdiffusion.policy.report import fmt_stat, tables_2_3

T4_LABELS = {"full": "Full", "no_speech_prior": "No speech (prior)", "no_speech_zero": "No speech (zero)",
             "no_odas_prior": "No ODAS (prior)", "no_odas_zero": "No ODAS (zero)", "past_motion_only": "Past motion only",
             "token_roles": "Removed: token roles", "recognizer_latent": "Removed: recognizer latent",
             "bev_role_maps": "Removed: BEV role maps", "field_role_readout": "Removed: field role readout",
             "occupancy": "Removed: occupancy channel (emptied at inference)"}
T5_ROWS = [("mean_error_deg", "Mean error (deg) ↓", 1), ("windowed_error_deg", "Windowed error (deg) ↓", 1),
           ("windows_within_15deg_pct", "Windows <= 15 deg (%) ↑", 0), ("compute_mean_ms", "Mean compute (ms) ↓", 2),
           ("compute_p95_ms", "P95 compute (ms) ↓", 2), ("median_replan_period_ms", "Median replan period (ms)", 1),
           ("final_distance_mean_m", "Final source distance, mean (m) ↓", 2),
           ("final_distance_median_m", "Final source distance, median (m) ↓", 2)]
PLANNERS = ("acousticdiffusion", "astar", "rrtstar")
"""The planners with a paper column; ``ad_paper`` (the paper-faithful blind policy, one draw) sits beside AD."""
EXTRA_T5 = [("pressed_pct", "Time pressed into obstacles (% of trial time) ↓", 2),
            ("bearing_change_median_deg", "Median end-point bearing change between plans (deg) ↓", 1)]


def table4(t4: dict[str, Any], blind: tuple[str, dict[str, Any]] | None = None) -> list[str]:
    lines = [f"### Table IV: conditioning ablations (model `{t4['model']}`, sampler {t4.get('sampler', 'ddim16')})", "",
             "Inputs removed at inference time (`eval/ablation.py`). In our normalized BEV a flat belief is 0, so",
             "the prior and zero schemes differ only in the readouts and token values.", "",
             "| conditioning | bearing (deg) | paper | within 30 deg (%) | paper | roughness / expert |", "|---|---|---|---|---|---|"]
    for key, row in t4["rows"].items():
        (pb, pbs), (pw, pws) = PAPER_T4.get(key, ((float("nan"), 0.0), (float("nan"), 0.0)))
        paper_b = f"{pb:.2f} ± {pbs:.2f}" if key in PAPER_T4 else ""
        paper_w = f"{pw:.2f} ± {pws:.2f}" if key in PAPER_T4 else ""
        lines.append(f"| {T4_LABELS[key]} | {fmt_stat(row['bearing_error_deg'])} | {paper_b} | "
                     f"{fmt_stat(row['within_30deg_pct'])} | {paper_w} | {fmt_stat(row['roughness_vs_expert'])} |")
    if blind is not None:
        name, t3 = blind
        lines.append(f"| No occupancy: the blind model `{name}` (trained without it, paper-faithful) | "
                     f"{fmt_stat(t3['bearing_error_deg'])} | 11.20 ± 0.33 | {fmt_stat(t3['within_30deg_pct'])} | "
                     f"91.78 ± 1.67 | {fmt_stat(t3['roughness_vs_expert'])} |")
    return lines


def table5(t5: dict[str, Any], trials: int, duration_s: float) -> list[str]:
    ours = [p for p in ("acousticdiffusion", "ad_ddim", "ad_paper") if p in t5]
    label = {"acousticdiffusion": "AD, default (ours)", "ad_ddim": "AD, default with the DDIM-16 teacher (ours)",
             "ad_paper": "AD, paper-faithful (ours)"}
    lines = [f"### Table V: closed loop ({trials} simulated trials of {duration_s:.0f} s per planner)", "",
             "Same scenes, start poses and simulator seeds for every planner (`eval/closed_loop.py`); bearing error",
             "is each plan's end-point bearing to the caller from the plan's pose (a plan that does not move points",
             "where the robot faces); windowed = minimum within each 10.24 s window, averaged. Compute: the policy's",
             "whole replan for AD, the search alone for A* / RRT* (their costmap build is reported in results.json).",
             "The simulator refuses any step into an obstacle and counts the refused 8 ms hops. **AD, default**: the",
             "runtime's shipped planner (its default model and sampler, `[candidates]` of robot.toml) with the simulated",
             "2-D lidar's grid every 0.1 s (docs/simulator.md); **with the DDIM-16 teacher**: the same planner drawing",
             "its candidates with 16 DDIM steps instead of the one-step student (`[runtime] sampler = \"ddim16\"`);",
             "**AD, paper-faithful**: the blind model, one draw, DDIM-16, heading-aligned, no grid (as in the paper);",
             "the baselines plan on the true costmap. Time pressed = refused hops x 8 ms over the trial time; bearing",
             "change = |change| of the end point's odom-frame bearing between successive plans.", "",
             "| metric | " + " | ".join(label[p] for p in ours) + " | paper | A* (ours) | paper | RRT* (ours) | paper (RRT) |",
             "|---|" + "---|" * len(ours) + "---|---|---|---|---|---|"]
    for key, name, d in T5_ROWS:
        cells = [f"{t5[p][key]:.{d}f}" for p in ours] + [f"{PAPER_T5['acousticdiffusion'][key]:.{d}f}"]
        for p in PLANNERS[1:]:
            cells += [f"{t5[p][key]:.{d}f}", f"{PAPER_T5[p][key]:.{d}f}"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    order = [*ours, "astar", "rrtstar"]
    for key, name, d in EXTRA_T5:
        lines.append(f"| {name} | " + " | ".join(f"{t5[p][key]:.{d}f}" for p in ours)
                     + f" | | {t5['astar'][key]:.{d}f} | | {t5['rrtstar'][key]:.{d}f} | |")
    a_fd, a_me = t5["astar"]["final_distance_mean_m"], t5["astar"]["mean_error_deg"]
    ratio = {p: (t5[p]["final_distance_mean_m"] / a_fd, t5[p]["mean_error_deg"] / a_me) for p in order}
    lines.append("| Final distance / A*'s, mean error / A*'s | " + " | ".join(
        f"{ratio[p][0]:.2f}, {ratio[p][1]:.2f}" for p in ours) + " | | 1.00, 1.00 | | "
        f"{ratio['rrtstar'][0]:.2f}, {ratio['rrtstar'][1]:.2f} | |")
    lines.append(f"| Start distance, mean (m) | {t5['acousticdiffusion']['start_distance_mean_m']:.2f} | "
                 + "| " * (len(ours) - 1) + "| | | | | |")
    lines.append("| Hops pressed against an obstacle (8 ms each) | " + " | ".join(
        str(t5[p]["blocked_hops"]) for p in ours) + " | | " + " | | ".join(str(t5[p]["blocked_hops"]) for p in order[-2:]) + " | |")
    ad, a, r = (t5[p] for p in PLANNERS)
    better = ad["mean_error_deg"] < min(a["mean_error_deg"], r["mean_error_deg"]) and \
        ad["final_distance_mean_m"] < min(a["final_distance_mean_m"], r["final_distance_mean_m"])
    lines += ["", ("AcousticDiffusion has both the lowest mean bearing error and the lowest final source distance "
                   "on these trials, as in the paper." if better else
                   "AcousticDiffusion does **not** have both the lowest mean bearing error and the lowest final source "
                   f"distance on these trials (mean error AD {ad['mean_error_deg']:.1f} vs A* {a['mean_error_deg']:.1f} / "
                   f"RRT* {r['mean_error_deg']:.1f} deg; final distance {ad['final_distance_mean_m']:.2f} vs "
                   f"{a['final_distance_mean_m']:.2f} / {r['final_distance_mean_m']:.2f} m). The baselines are not tuned down.")]
    if "ad_ddim" in t5:
        dd = t5["ad_ddim"]
        diff = [x - y for x, y in zip(ad["final_distance_per_trial"], dd["final_distance_per_trial"])]
        n = len(diff)
        mean = sum(diff) / n
        sem = (sum((x - mean) ** 2 for x in diff) / (n - 1) / n) ** 0.5 if n > 1 else float("nan")
        lines += ["", f"One-step student against its DDIM-16 teacher in the same planner: final distance "
                      f"{ad['final_distance_mean_m']:.2f} vs {dd['final_distance_mean_m']:.2f} m (paired difference "
                      f"{mean:+.3f} m, standard error {sem:.3f} m over {n} trials), mean error "
                      f"{ad['mean_error_deg']:.1f} vs {dd['mean_error_deg']:.1f} deg, compute {ad['compute_mean_ms']:.1f} vs "
                      f"{dd['compute_mean_ms']:.1f} ms per replan."]
    return lines


def _ordered(off: dict[str, Any]) -> dict[str, Any]:
    """The offline results with the models in reading order whatever the JSON's key order: the runtime's
    default (Table IV's model) first, then the other Table IV models, then the rest by name."""
    first = [off["table4"]["model"]] + [t["model"] for t in off.get("table4_more", [])] if "table4" in off else []
    names = [n for n in first if n in off["models"]] + sorted(n for n in off["models"] if n not in first)
    return {**off, "models": {n: off["models"][n] for n in names}}


def markdown(results: dict[str, Any], quick: bool = False) -> str:
    off = _ordered(results["offline"])
    cl = results["closed_loop"]
    lines = ["# Results", "",
             f"Regenerate everything with `{results['command']}` ({results['wall_s'] / 60:.1f} min on the 2-core development VM).",
             *(["", "**Quick smoke run: 48 windows, one seed, two short trials; not a result.**"] if quick else []), "",
             f"Offline: validation split `{results['val']}` ({off['windows']} windows), sampling seeds {off['seeds']}, mean ± "
             "sample std over seeds, onnxruntime path, no ODAS steering. Models: "
             + ", ".join(f"`{k}` ({v})" for k, v in results["models"].items()) + ".", ""]
    lines += tables_2_3(off)
    blind = next(((n, m["table3"]) for n, m in off["models"].items() if n != off["table4"]["model"]
                  and not m.get("occupancy") and m["prediction"] == off["models"][off["table4"]["model"]]["prediction"]), None)
    lines += [""] + table4(off["table4"], blind if off["models"][off["table4"]["model"]].get("occupancy") else None)
    for more in off.get("table4_more", []):
        lines += [""] + table4(more)
    lines += [""] + table5(results["table5"], cl["trials"], cl["duration_s"])
    lines += ["", "### Figures", "",
              f"![closed-loop trajectories over AD's belief]({results['figures']['trajectories']})", "",
              f"![closed-loop bearing error over time and histogram]({results['figures']['error']})", "",
              *([f"![plan-to-plan consistency]({results['figures']['consistency']})", ""] if "consistency" in results["figures"] else [])]
    return "\n".join(lines)
