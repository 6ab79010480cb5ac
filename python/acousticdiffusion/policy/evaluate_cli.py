"""``acousticdiffusion evaluate-policy``: the paper's offline Tables II and III for exported policies.

Samples every validation window with three seeds through the ONNX runtime path (no ODAS steering,
as in the paper's ablations) and writes ``results.json`` and a markdown report with the paper's
values beside ours.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

# paper Table III (mean, std) and Table II
PAPER_T3 = {
    "epsilon": {"bearing_error_deg": (11.20, 0.33), "caller_directed_pct": (89.64, 0.98), "within_30deg_pct": (91.78, 1.67),
                "ade_m": (0.329, None), "fde_m": (0.725, None), "roughness_vs_expert": (76.98, None)},
    "sample": {"bearing_error_deg": (17.42, 0.07), "caller_directed_pct": (87.05, 0.39), "within_30deg_pct": (80.86, 0.20),
               "ade_m": (0.285, None), "fde_m": (0.846, None), "roughness_vs_expert": (136.29, None)},
}
PAPER_T2 = {
    "alignment_45deg_pct": {"female": (97.29, 1.30, 160), "male": (96.32, 0.74, 136)},
    "rejection_pct": {"domestic": (89.20, 0.81, 71), "laughter": (98.61, 0.00, 72), "music": (95.96, 0.00, 99),
                      "instrument": (98.99, 0.87, 66), "telephone": (95.99, 1.07, 108)},
    "help_vs_competing_pct": (91.07, 0.89, 112),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", type=Path, action="append", required=True,
                        help="exported policy folder; give it twice to compare epsilon and x0 models")
    parser.add_argument("--val", type=Path, required=True, help="validation split (acousticdiffusion synth --split val)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="sampling seeds (default 0 1 2)")
    parser.add_argument("--out", type=Path, required=True, help="folder for results.json and results.md")
    parser.add_argument("--threads", type=int, default=2)


def _fmt(stat: dict[str, float], digits: int = 2) -> str:
    if "mean" not in stat:
        return "n/a"
    return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"


def _paper(v: tuple) -> str:
    return f"{v[0]:.2f}" + (f" ± {v[1]:.2f}" if v[1] is not None else "")


def report(results: dict[str, Any], val: Path, seeds: list[int], command: str) -> str:
    lines = ["# Results: offline evaluation of the policy", "",
             f"Regenerate with `{command}` (docs/policy.md has the whole recipe).", "",
             f"Validation split `{val}` ({results['windows']} windows), sampling seeds {seeds}, mean ± sample std over "
             "seeds, onnxruntime path, no ODAS steering.", ""]
    return "\n".join(lines + tables_2_3(results)) + "\n"


def tables_2_3(results: dict[str, Any]) -> list[str]:
    """Markdown of Tables III and II (per model) with the paper's values and the expert's beside ours."""
    lines = ["### Table III: prediction target", "",
              "The expert column scores the supervision itself on the same windows: the ceiling an imitating",
              "policy can reach on this data (the paper does not report it).", "",
              "| metric | " + " | ".join(f"{name} ({m['prediction']}) | paper" for name, m in results["models"].items())
              + " | expert |", "|---|" + "---|---|" * len(results["models"]) + "---|"]
    keys = [("bearing_error_deg", "Bearing error (deg) ↓", 2), ("caller_directed_pct", "Caller-directed (%) ↑", 2),
            ("within_30deg_pct", "Within 30 deg (%) ↑", 2), ("ade_m", "ADE (m) ↓", 3), ("fde_m", "FDE (m) ↓", 3),
            ("roughness_vs_expert", "Roughness / expert ↓", 2)]
    for key, label, digits in keys:
        row = [label]
        for m in results["models"].values():
            row += [_fmt(m["table3"][key], digits), _paper(PAPER_T3[m["prediction"]][key])]
        row.append(f"{results['expert']['table3'][key]['mean']:.{digits}f}")
        lines.append("| " + " | ".join(row) + " |")
    for name, m in results["models"].items():
        t2 = m["table2"]
        e2 = results["expert"]["table2"]
        lines += ["", f"### Table II: human-directed navigation ({name})", "",
                  "| source class | N (ours / paper) | rate % (ours) | paper | expert |", "|---|---|---|---|---|"]
        for voice, (pm, ps, pn) in PAPER_T2["alignment_45deg_pct"].items():
            s = t2["alignment_45deg_pct"][voice]
            lines.append(f"| caller alignment within 45 deg, {voice} | {s['n']} / {pn} | {_fmt(s)} | {pm:.2f} ± {ps:.2f} "
                         f"| {e2['alignment_45deg_pct'][voice].get('mean', float('nan')):.2f} |")
        for cls, (pm, ps, pn) in PAPER_T2["rejection_pct"].items():
            s = t2["rejection_pct"][cls]
            lines.append(f"| distractor rejection, {cls} | {s['n']} / {pn} | {_fmt(s)} | {pm:.2f} ± {ps:.2f} "
                         f"| {e2['rejection_pct'][cls].get('mean', float('nan')):.2f} |")
        pm, ps, pn = PAPER_T2["help_vs_competing_pct"]
        s = t2["help_vs_competing_pct"]
        lines.append(f"| HELP caller over competing speaker | {s['n']} / {pn} | {_fmt(s)} | {pm:.2f} ± {ps:.2f} "
                     f"| {e2['help_vs_competing_pct'].get('mean', float('nan')):.2f} |")
        if "no_caller" in t2:
            nc, enc = t2["no_caller"], e2["no_caller"]
            lines.append(f"| no caller: median end-point displacement (m) | {nc['n']} / 118 | "
                         f"{_fmt(nc['median_displacement_m'])} | 0.27 (expert 0.24) | "
                         f"{enc['median_displacement_m']['mean']:.2f} |")
            lines.append(f"| no caller: within 0.05 m (%) | {nc['n']} / 118 | {_fmt(nc['within_0.05m_pct'])} | 1.69 | "
                         f"{enc['within_0.05m_pct']['mean']:.2f} |")
    return lines


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.pipeline import evaluate_policy

    results = evaluate_policy(args.model, args.val, args.seeds, args.threads)
    atomic.write_json(args.out / "results.json", results)
    command = "acousticdiffusion evaluate-policy " + " ".join(
        [f"--model {m}" for m in args.model] + [f"--val {args.val}", "--seeds " + " ".join(map(str, args.seeds)),
                                                f"--out {args.out}"])
    atomic.write_text(args.out / "results.md", report(results, args.val, args.seeds, command))
    print(json.dumps({name: {k: m["table3"][k] for k in ("bearing_error_deg", "within_30deg_pct")}
                      for name, m in results["models"].items()}))
    return 0
