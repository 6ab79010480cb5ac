"""``acousticdiffusion fit-recognition-model``: fit the dataset's ``odas`` recognition model on the corpus.

```bash
acousticdiffusion fit-recognition-model --corpus data/odas_corpus --corpus runs/odas_val_extra \\
    --out python/acousticdiffusion/models/recognizer/odas_recognition.json --plot docs/img/recognition_model.png
```

Replays the shipped recognizer (or ``--checkpoint``) on the labelled tracks of the corpora's split
(default ``val``: tracks the recognizer was not fitted on, so its errors are those it makes on new
audio) and writes the fitted statistics (``dataset/recognition.py``) with their report.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from acousticdiffusion import atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--corpus", type=Path, action="append", required=True, help="corpus folder (repeatable)")
    parser.add_argument("--split", choices=("fit", "val", "all"), default="val",
                        help="val (default): the recognizer's held-out tracks, where it errs as it will on new audio")
    parser.add_argument("--checkpoint", type=Path, help="recognizer checkpoint (default: the shipped one)")
    parser.add_argument("--out", type=Path, required=True, help="statistics JSON to write")
    parser.add_argument("--plot", type=Path, help="also write the figure of docs/simulator.md here")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.dataset.recognition_fit import fit_stats, plot_stats
    from acousticdiffusion.recognizer.fit.corpus_eval import replay_decisions
    from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
    from acousticdiffusion.recognizer.interface import load_recognizer

    tracks = [t for root in args.corpus for t in corpus_tracks(root, None if args.split == "all" else args.split)]
    if not tracks:
        raise SystemExit(f"{', '.join(map(str, args.corpus))}: no labelled tracks in split {args.split!r}")
    rec = load_recognizer(args.checkpoint)
    dec = replay_decisions(rec, tracks)
    stats = fit_stats(dec)
    stats.report.update({"corpus": [str(c) for c in args.corpus], "split": args.split,
                         "checkpoint": str(args.checkpoint) if args.checkpoint else "shipped"})
    atomic.write_json(args.out, stats.to_json())
    if args.plot:
        plot_stats(stats, dec, args.plot)
    print(json.dumps(stats.to_json(), indent=1))
    return 0
