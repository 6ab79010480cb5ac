"""Markdown of the paper's offline Tables II and III for ``evaluate_policy`` results, with the paper's
values and the expert's beside ours (``evaluate-policy`` and ``eval`` write it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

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



def fmt_stat(stat: dict[str, float], digits: int = 2) -> str:
    """``mean ± std`` of a statistic, ``n/a`` when it has none."""
    if "mean" not in stat:
        return "n/a"
    return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"


def _paper(v: tuple) -> str:
    return f"{v[0]:.2f}" + (f" ± {v[1]:.2f}" if v[1] is not None else "")


def report(results: dict[str, Any], val: Path, seeds: list[int], command: str) -> str:
    """The ``results.md`` of ``evaluate-policy``."""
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
              "| metric | " + " | ".join(f"{name} ({m['prediction']}, {m.get('sampler', 'ddim16')}) | paper"
                                         for name, m in results["models"].items())
              + " | expert |", "|---|" + "---|---|" * len(results["models"]) + "---|"]
    keys = [("bearing_error_deg", "Bearing error (deg) ↓", 2), ("caller_directed_pct", "Caller-directed (%) ↑", 2),
            ("within_30deg_pct", "Within 30 deg (%) ↑", 2), ("ade_m", "ADE (m) ↓", 3), ("fde_m", "FDE (m) ↓", 3),
            ("roughness_vs_expert", "Roughness / expert ↓", 2)]
    for key, label, digits in keys:
        row = [label]
        for m in results["models"].values():
            row += [fmt_stat(m["table3"][key], digits), _paper(PAPER_T3[m["prediction"]][key])]
        row.append(f"{results['expert']['table3'][key]['mean']:.{digits}f}")
        lines.append("| " + " | ".join(row) + " |")
    for name, m in results["models"].items():
        t2 = m["table2"]
        e2 = results["expert"]["table2"]
        lines += ["", f"### Table II: human-directed navigation ({name})", "",
                  "| source class | N (ours / paper) | rate % (ours) | paper | expert |", "|---|---|---|---|---|"]
        for voice, (pm, ps, pn) in PAPER_T2["alignment_45deg_pct"].items():
            s = t2["alignment_45deg_pct"][voice]
            lines.append(f"| caller alignment within 45 deg, {voice} | {s['n']} / {pn} | {fmt_stat(s)} | {pm:.2f} ± {ps:.2f} "
                         f"| {e2['alignment_45deg_pct'][voice].get('mean', float('nan')):.2f} |")
        for cls, (pm, ps, pn) in PAPER_T2["rejection_pct"].items():
            s = t2["rejection_pct"][cls]
            lines.append(f"| distractor rejection, {cls} | {s['n']} / {pn} | {fmt_stat(s)} | {pm:.2f} ± {ps:.2f} "
                         f"| {e2['rejection_pct'][cls].get('mean', float('nan')):.2f} |")
        pm, ps, pn = PAPER_T2["help_vs_competing_pct"]
        s = t2["help_vs_competing_pct"]
        lines.append(f"| HELP caller over competing speaker | {s['n']} / {pn} | {fmt_stat(s)} | {pm:.2f} ± {ps:.2f} "
                     f"| {e2['help_vs_competing_pct'].get('mean', float('nan')):.2f} |")
        if "no_caller" in t2:
            nc, enc = t2["no_caller"], e2["no_caller"]
            lines.append(f"| no caller: median end-point displacement (m) | {nc['n']} / 118 | "
                         f"{fmt_stat(nc['median_displacement_m'])} | 0.27 (expert 0.24) | "
                         f"{enc['median_displacement_m']['mean']:.2f} |")
            lines.append(f"| no caller: within 0.05 m (%) | {nc['n']} / 118 | {fmt_stat(nc['within_0.05m_pct'])} | 1.69 | "
                         f"{enc['within_0.05m_pct']['mean']:.2f} |")
    return lines
