"""Command-line entry point: ``acousticdiffusion <command> ...``.

Each command lives in its own module that exposes ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported only when their command runs, so ``acousticdiffusion --help`` and the robot
runtime never pull in training dependencies.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

# command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("acousticdiffusion.demo", "run the end-to-end demo and write a report with plots"),
    "bench": ("acousticdiffusion.bench.cli", "run a benchmark and print one JSON object"),
    "fit-recognizer": ("acousticdiffusion.recognizer.fit_cli", "fit the recognizer heads and thresholds, write a checkpoint"),
    "odas-emulate": ("acousticdiffusion.odas.emulate_cli", "replay an ODAS capture to a listener over TCP, as ODAS would"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="acousticdiffusion", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        module = importlib.import_module(module_name)
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(cmd)
        cmd.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("acousticdiffusion").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    try:
        return int(args._module.run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
