"""Command-line arguments that ``train`` and ``distill`` share (one place for their names and help)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_run_arguments(parser: argparse.ArgumentParser, *, table: str, config_help: str, val_help: str,
                      out_help: str) -> None:
    """``--data``, ``--val``, ``--out``, ``--config``, ``--steps`` (overrides ``table.steps``) and
    ``--no-progress``."""
    parser.add_argument("--data", type=Path, required=True, help="training split folder (acousticdiffusion synth)")
    parser.add_argument("--val", type=Path, help=val_help)
    parser.add_argument("--out", type=Path, required=True, help=out_help)
    parser.add_argument("--config", type=Path, help=config_help)
    parser.add_argument("--steps", type=int, help=f"override {table}.steps")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
