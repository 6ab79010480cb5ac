"""``acousticdiffusion recognizer-report``: the speech gate and distress on real separated tracks.

```bash
acousticdiffusion recognizer-report --corpus data/odas_corpus --split val --out runs/recognizer-report \\
    --baseline old-checkpoint-dir            # compare with another checkpoint (e.g. today's gate)
```

Replays every labelled track of the split through ``Recognizer.process`` as the runtime runs it
and writes ``<out>/<name>.json`` (``score``: rates per class, per distractor, per level, the
confusion table, caller latency; distress vs calm per decision), ``report.md`` (the tables of
docs/recognizer.md) and ``latency.png`` (share of callers attracted vs time since first sound).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--corpus", type=Path, action="append", required=True, help="corpus folder (repeatable)")
    parser.add_argument("--split", choices=("fit", "val", "all"), default="val")
    parser.add_argument("--checkpoint", type=Path, help="recognizer checkpoint (default: the shipped one)")
    parser.add_argument("--baseline", type=Path, help="a second checkpoint to compare (e.g. today's gate)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--hop-s", type=float, default=0.5, help="seconds of a track's audio between decisions")
    parser.add_argument("--first-s", type=float, default=None,
                        help="a track's first decision after this much audio (default one hop; earlier, it may "
                             "only open the gate: the runtime's [runtime] recognizer_first_s)")


def distress_score(decisions: Sequence[Any], threshold: float) -> dict[str, Any]:
    """Distress vs calm on speech tracks: callers should be >= threshold, calm speakers below."""
    ok: list[bool] = []
    for d in decisions:
        if d.track.speech and d.distress is not None:
            ok += list((np.asarray(d.distress) >= threshold) == (d.track.role == "caller"))
    return {"n": len(ok), "accuracy": float(np.mean(ok)) if ok else float("nan")}


def _table(title: str, rows: dict[str, dict[str, Any]]) -> list[str]:
    cols = title.count("|") + 3
    out = [f"| {title} | decisions | correct |", "|" + "---|" * cols]
    out += [f"| {k} | {v['n']} | {100 * v['rate']:.1f} % |" for k, v in rows.items()]
    return out + [""]


def markdown(results: dict[str, dict[str, Any]]) -> str:
    lines: list[str] = []
    for name, r in results.items():
        s = r["score"]
        lines += [f"### {name}", "",
                  f"Speech ATTRACT {100 * s['speech_attract']['rate']:.1f} % of {s['speech_attract']['n']} decisions, "
                  f"non-speech NEUTRAL {100 * s['nonspeech_neutral']['rate']:.1f} % of {s['nonspeech_neutral']['n']}; "
                  f"distress vs calm {100 * r['distress']['accuracy']:.1f} % of {r['distress']['n']}; caller latency "
                  f"(first sound to first ATTRACT) median {s['latency_median_s']:.2f} s, P90 {s['latency_p90_s']:.2f} s, "
                  f"{s['latency_missed']} of {s['latency_callers']} callers never attracted.", ""]
        conf = ["| class | ATTRACT | NEUTRAL |", "|---|---|---|"]
        conf += [f"| {c} | {v['ATTRACT']} | {v['NEUTRAL']} |" for c, v in s["confusion"].items()]
        lines += conf + [""]
        lines += _table("class", s["per_class"]) + _table("class | competing source", s["per_distractor"])
        lines += _table("speech? | level at 1 m", s["per_level"])
        lines += _table("speech? | other sources in the scene", s["per_other_sources"])
    return "\n".join(lines)


def plot_latency(results: dict[str, dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    grid = np.linspace(-1.0, 12.0, 261)
    for name, r in results.items():
        lat = np.asarray(r["score"]["latency_s"], dtype=float)
        if lat.size:
            ax.step(grid, [(lat <= g).mean() for g in grid], where="post", label=f"{name} ({lat.size} callers)")
    ax.axvline(1.0, color="grey", ls=":", lw=1)
    ax.axvline(2.0, color="grey", ls="--", lw=1)
    ax.set_xlabel("time since the caller's first sound (s)")
    ax.set_ylabel("share of callers attracted at least once")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.recognizer.fit.corpus_eval import replay_decisions, score
    from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
    from acousticdiffusion.recognizer.interface import default_checkpoint_dir, load_recognizer

    tracks = [t for root in args.corpus for t in corpus_tracks(root, None if args.split == "all" else args.split)]
    if not tracks:
        raise SystemExit(f"no labelled tracks in split {args.split!r} of {', '.join(map(str, args.corpus))}")
    cks = {"shipped" if args.checkpoint is None else args.checkpoint.name: args.checkpoint or default_checkpoint_dir()}
    if args.baseline:
        cks[f"baseline ({args.baseline.name})"] = args.baseline
    results: dict[str, dict[str, Any]] = {}
    for name, ck in cks.items():
        rec = load_recognizer(ck)
        dec = replay_decisions(rec, tracks, args.hop_s, first_s=args.first_s)
        results[name] = {"checkpoint": str(ck), "tracks": len(tracks), "score": score(dec),
                         "distress": distress_score(dec, rec.checkpoint.thresholds.distress)}
        atomic.write_json(args.out / f"{name.split(' ')[0]}.json", results[name])
        s = results[name]["score"]
        print(f"{name}: speech ATTRACT {s['speech_attract']['rate']:.3f}, non-speech NEUTRAL "
              f"{s['nonspeech_neutral']['rate']:.3f}, distress {results[name]['distress']['accuracy']:.3f}, latency "
              f"median {s['latency_median_s']:.2f} s P90 {s['latency_p90_s']:.2f} s ({s['latency_missed']} missed)")
    atomic.write_text(args.out / "report.md", markdown(results))
    plot_latency(results, args.out / "latency.png")
    print(f"wrote {args.out / 'report.md'} and {args.out / 'latency.png'}")
    return 0
