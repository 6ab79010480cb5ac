"""``acousticdiffusion config [NAME]``: the shipped default configs, to read or to copy and edit.

With no name, lists them; with a name (``robot``, ``synth``, ``field``, ``policy``), prints that
file, or writes a copy with ``--out`` (never over an existing file unless ``--force``). Every shipped
file holds the built-in defaults, so a copy only needs the keys a robot changes.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", default=None, help="shipped config (robot, synth, field, policy); none: list them")
    parser.add_argument("--out", type=Path, default=None, help="write a copy here instead of printing it")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.resources import shipped_config, shipped_configs

    if args.name is None:
        for name in shipped_configs():
            print(f"{name}\t{shipped_config(name)}")
        return 0
    try:
        text = shipped_config(args.name).read_text()
    except FileNotFoundError as exc:
        log.error("%s", exc)
        return 2
    if args.out is None:
        print(text, end="")
        return 0
    if args.out.exists() and not args.force:
        log.error("%s exists (use --force to overwrite)", args.out)
        return 2
    atomic.write_text(args.out, text)
    log.info("wrote %s", args.out)
    return 0
