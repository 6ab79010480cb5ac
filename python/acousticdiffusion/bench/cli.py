"""``acousticdiffusion bench TARGET [--json]``: run one benchmark target.

Each target module exposes ``add_arguments(parser)`` and ``run(args) -> dict``; the dict is printed
as one JSON object with ``--json``, or as an aligned table otherwise.
"""

from __future__ import annotations

import argparse
import importlib
import json

# target -> module
TARGETS: dict[str, str] = {
    "field": "acousticdiffusion.bench.field",
    "recognizer": "acousticdiffusion.bench.recognizer",
    "planners": "acousticdiffusion.bench.planners",
    "odas": "acousticdiffusion.bench.odas",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    for name, module_name in TARGETS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=(module.__doc__ or name).splitlines()[0])
        p.add_argument("--json", action="store_true", help="print one JSON object")
        module.add_arguments(p)
        p.set_defaults(_target=module)


def run(args: argparse.Namespace) -> int:
    result = args._target.run(args)
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(k) for k in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return 0
