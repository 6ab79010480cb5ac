"""``acousticdiffusion sim-fit``: fit the DoA simulator to the real ODAS captures, write the report."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--captures", type=Path, default=None, help="odas-captures folder (default: $AD_ODAS_CAPTURES or ../shared)")
    parser.add_argument("--docs", type=Path, default=None, help="where simulator.md, simulator_fit.json and plots go (default: ./docs, the current directory's)")
    parser.add_argument("--seeds", type=int, default=24, help="simulated runs per capture scene")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.sim.fit import run_fit

    run_fit(args.captures, args.docs, args.seeds)
    return 0
