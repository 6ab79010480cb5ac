"""``docs/results.md`` from the numbers of ``acousticdiffusion eval`` (every table with the paper beside ours)."""

from __future__ import annotations

from typing import Any

from acousticdiffusion.eval.ablation import PAPER_T4
from acousticdiffusion.eval.closed_loop import PAPER_T5
from acousticdiffusion.policy.report import fmt_stat, tables_2_3

T4_LABELS = {"full": "Full", "no_speech_prior": "No speech (prior)", "no_speech_zero": "No speech (zero)",
             "no_odas_prior": "No ODAS (prior)", "no_odas_zero": "No ODAS (zero)", "past_motion_only": "Past motion only",
             "token_roles": "Removed: token roles", "recognizer_latent": "Removed: recognizer latent",
             "bev_role_maps": "Removed: BEV role maps", "field_role_readout": "Removed: field role readout"}
T5_ROWS = [("mean_error_deg", "Mean error (deg) ↓", 1), ("windowed_error_deg", "Windowed error (deg) ↓", 1),
           ("windows_within_15deg_pct", "Windows <= 15 deg (%) ↑", 0), ("compute_mean_ms", "Mean compute (ms) ↓", 2),
           ("compute_p95_ms", "P95 compute (ms) ↓", 2), ("median_replan_period_ms", "Median replan period (ms)", 1),
           ("final_distance_mean_m", "Final source distance, mean (m) ↓", 2),
           ("final_distance_median_m", "Final source distance, median (m) ↓", 2)]
PLANNERS = ("acousticdiffusion", "astar", "rrtstar")


def table4(t4: dict[str, Any]) -> list[str]:
    lines = [f"### Table IV: conditioning ablations (model `{t4['model']}`)", "",
             "Inputs removed at inference time (`eval/ablation.py`). In our normalized BEV a flat belief is 0, so",
             "the prior and zero schemes differ only in the readouts and token values.", "",
             "| conditioning | bearing (deg) | paper | within 30 deg (%) | paper | roughness / expert |", "|---|---|---|---|---|---|"]
    for key, row in t4["rows"].items():
        (pb, pbs), (pw, pws) = PAPER_T4[key]
        lines.append(f"| {T4_LABELS[key]} | {fmt_stat(row['bearing_error_deg'])} | {pb:.2f} ± {pbs:.2f} | "
                     f"{fmt_stat(row['within_30deg_pct'])} | {pw:.2f} ± {pws:.2f} | {fmt_stat(row['roughness_vs_expert'])} |")
    return lines


def table5(t5: dict[str, Any], trials: int, duration_s: float) -> list[str]:
    lines = [f"### Table V: closed loop ({trials} simulated trials of {duration_s:.0f} s per planner)", "",
             "Same scenes, start poses and simulator seeds for every planner (`eval/closed_loop.py`); bearing error",
             "is each plan's end-point bearing to the caller from the plan's pose (a plan that does not move points",
             "where the robot faces); windowed = minimum within each 10.24 s window, averaged. Compute: the policy's",
             "whole replan for AD, the search alone for A* / RRT* (their costmap build is reported in results.json).",
             "The policy sees no map (as in the paper; the expert it imitates avoided obstacles): the simulator refuses",
             "any step into an obstacle and counts the refused 8 ms hops; the baselines plan on the costmap.", "",
             "| metric | AD (ours) | paper | A* (ours) | paper | RRT* (ours) | paper (RRT) |", "|---|---|---|---|---|---|---|"]
    for key, label, d in T5_ROWS:
        cells = []
        for p in PLANNERS:
            cells += [f"{t5[p][key]:.{d}f}", f"{PAPER_T5[p][key]:.{d}f}"]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append(f"| Start distance, mean (m) | {t5['acousticdiffusion']['start_distance_mean_m']:.2f} | | | | | |")
    lines.append("| Hops pressed against an obstacle (8 ms each) | " + " | | ".join(str(t5[p]["blocked_hops"]) for p in PLANNERS) + " | |")
    ad, a, r = (t5[p] for p in PLANNERS)
    better = ad["mean_error_deg"] < min(a["mean_error_deg"], r["mean_error_deg"]) and \
        ad["final_distance_mean_m"] < min(a["final_distance_mean_m"], r["final_distance_mean_m"])
    lines += ["", ("AcousticDiffusion has both the lowest mean bearing error and the lowest final source distance "
                   "on these trials, as in the paper." if better else
                   "AcousticDiffusion does **not** have both the lowest mean bearing error and the lowest final source "
                   f"distance on these trials (mean error AD {ad['mean_error_deg']:.1f} vs A* {a['mean_error_deg']:.1f} / "
                   f"RRT* {r['mean_error_deg']:.1f} deg; final distance {ad['final_distance_mean_m']:.2f} vs "
                   f"{a['final_distance_mean_m']:.2f} / {r['final_distance_mean_m']:.2f} m). The baselines are not tuned down.")]
    return lines


def markdown(results: dict[str, Any], quick: bool = False) -> str:
    off = results["offline"]
    cl = results["closed_loop"]
    lines = ["# Results", "",
             f"Regenerate everything with `{results['command']}` ({results['wall_s'] / 60:.1f} min on the 2-core development VM).",
             *(["", "**Quick smoke run: 48 windows, one seed, two short trials; not a result.**"] if quick else []), "",
             f"Offline: validation split `{results['val']}` ({off['windows']} windows), sampling seeds {off['seeds']}, mean ± "
             "sample std over seeds, onnxruntime path, no ODAS steering. Models: "
             + ", ".join(f"`{k}` ({v})" for k, v in results["models"].items()) + ".", ""]
    lines += tables_2_3(off)
    lines += [""] + table4(off["table4"])
    lines += [""] + table5(results["table5"], cl["trials"], cl["duration_s"])
    lines += ["", "### Figures", "",
              f"![closed-loop trajectories over AD's belief]({results['figures']['trajectories']})", "",
              f"![closed-loop bearing error over time and histogram]({results['figures']['error']})", ""]
    return "\n".join(lines)
