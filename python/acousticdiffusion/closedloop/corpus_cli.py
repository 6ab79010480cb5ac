"""``acousticdiffusion emulated-corpus``: write (or resume) the emulated corpus, the emulator's own
labelled separated tracks in the real-ODAS corpus's format (docs/corpus.md, "The emulated corpus").

```bash
acousticdiffusion emulated-corpus --out runs/emulated_fit                       # 200 fit scenes (train clips)
acousticdiffusion emulated-corpus --out runs/emulated_val --split val --scenes 60  # the demo's clips
acousticdiffusion fit-recognizer --corpus data/odas_corpus --corpus runs/emulated_fit --out my-ckpt
```
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from acousticdiffusion.closedloop.corpus import EmulatedCorpusSpec

    d = EmulatedCorpusSpec()
    parser.add_argument("--out", type=Path, required=True, help="corpus folder (created; an existing one is resumed)")
    parser.add_argument("--scenes", type=int, default=d.scenes, help="number of scenes (default %(default)s)")
    parser.add_argument("--seed", type=int, default=d.seed, help="corpus seed (default %(default)s)")
    parser.add_argument("--duration", type=float, default=d.duration_s, help="seconds per scene (default %(default)s)")
    parser.add_argument("--split", choices=("fit", "val"), default=d.split,
                        help="fit: the train library's clips; val: the val library's, the demo's (default %(default)s)")
    parser.add_argument("--config", type=Path, default=None, help="synth TOML (default: the shipped synth.toml)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.closedloop.corpus import SPLITS, EmulatedCorpusSpec, build_emulated_corpus, check_resumable
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.scenes.library import get_library
    from acousticdiffusion.tomlconfig import ConfigError

    try:
        spec = EmulatedCorpusSpec(scenes=args.scenes, seed=args.seed, duration_s=args.duration, split=args.split)
        cfg = SynthConfig.from_toml(args.config or default_config_path())
        check_resumable(args.out, spec)
    except (ValueError, ConfigError, FileNotFoundError) as exc:
        log.error("%s", exc)
        return 2
    library = get_library(cfg.library, SPLITS[spec.split])
    try:
        man = build_emulated_corpus(args.out, spec, cfg, library, progress=not args.no_progress)
    except ValueError as exc:
        log.error("%s", exc)
        return 2
    print(json.dumps(man["totals"], indent=1))
    return 0
