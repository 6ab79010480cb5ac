"""``acousticdiffusion odas-corpus``: record (or resume) the labelled corpus of real odaslive output.

```bash
nice -n 10 acousticdiffusion odas-corpus --out data/odas_corpus                 # 64 scenes, resumable
acousticdiffusion odas-corpus --out data/odas_corpus --figures docs/img/corpus_spectrograms.png
acousticdiffusion odas-corpus --out data/odas_corpus --slice tests/data/odas_corpus --ids 0000,0004
```
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("data/odas_corpus"), help="corpus folder (default %(default)s)")
    parser.add_argument("--scenes", type=int, default=64, help="number of scenes (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="corpus seed (default %(default)s)")
    parser.add_argument("--duration", type=float, default=12.0, help="seconds per scene (default %(default)s)")
    parser.add_argument("--only", default="", help="comma-separated scene indices to record (default: all missing)")
    parser.add_argument("--figures", type=Path, default=None, help="write the spectrogram figure of docs/corpus.md here and stop")
    parser.add_argument("--slice", type=Path, default=None, metavar="DEST", help="copy scenes --ids to DEST (the CI slice) and stop")
    parser.add_argument("--ids", default="", help="scene ids for --slice, e.g. 0000,0004")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.odasloop.corpus import CorpusSpec, build_corpus, copy_slice
    from acousticdiffusion.odasloop.odaslive import OdasDied, OdasliveMissing, find_odaslive

    if args.slice is not None:
        try:
            copy_slice(args.out, args.slice, [s for s in args.ids.split(",") if s])
        except FileNotFoundError as exc:
            log.error("%s", exc)
            return 2
        print(f"slice {args.ids} -> {args.slice}")
        return 0
    if args.figures is not None:
        from acousticdiffusion.odasloop.corpus_figures import spectrogram_figure

        print(spectrogram_figure(args.out, args.figures))
        return 0
    try:
        spec = CorpusSpec(scenes=args.scenes, seed=args.seed, duration_s=args.duration)
        only = [int(s) for s in args.only.split(",") if s] or None
        binary = find_odaslive()
    except (OdasliveMissing, ValueError) as exc:
        log.error("%s", exc)
        return 2
    try:
        man = build_corpus(args.out, spec, binary, only)
    except (OdasDied, RuntimeError) as exc:
        log.error("%s (rerun the same command to resume)", exc)
        return 1
    print(json.dumps(man["totals"], indent=1))
    return 0
