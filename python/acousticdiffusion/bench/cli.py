"""``acousticdiffusion bench TARGET [--json] [target options]``: run one benchmark target.

Each target module exposes ``add_arguments(parser)`` and ``run(args) -> dict``; the dict is printed
as one JSON object with ``--json``, or as an aligned table otherwise. Only the chosen target's
module is imported.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging

log = logging.getLogger(__name__)

# target -> (module, one-line help)
TARGETS: dict[str, tuple[str, str]] = {
    "field": ("acousticdiffusion.bench.field", "belief-field tick latency vs the numpy reference"),
    "recognizer": ("acousticdiffusion.bench.recognizer", "recognizer windows per second per backend"),
    "odas": ("acousticdiffusion.bench.odas", "ODAS stream parser throughput vs Python's JSON decoder"),
    "planners": ("acousticdiffusion.bench.planners", "A* and RRT* latency, success and path length"),
    "synth": ("acousticdiffusion.bench.synth", "training-window synthesis throughput"),
    "policy": ("acousticdiffusion.bench.policy", "policy replan latency: DDIM-16 vs the one-step student (K candidates), onnxruntime vs torch"),
    "runtime": ("acousticdiffusion.bench.runtime", "live runtime tick latency per stage and memory, emulated ODAS at real time"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    lines = "\n".join(f"  {name:<11} {help_text}" for name, (_, help_text) in TARGETS.items())
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = f"targets:\n{lines}\n\n`acousticdiffusion bench TARGET --help` lists a target's options."
    parser.add_argument("target", choices=sorted(TARGETS), metavar="TARGET", help="what to benchmark")
    parser.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)


def target_parser(name: str) -> tuple[argparse.ArgumentParser, object]:
    module_name, help_text = TARGETS[name]
    module = importlib.import_module(module_name)
    p = argparse.ArgumentParser(prog=f"acousticdiffusion bench {name}", description=help_text)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    module.add_arguments(p)
    return p, module


def run(args: argparse.Namespace) -> int:
    parser, module = target_parser(args.target)
    targs = parser.parse_args(args.rest)
    try:
        result = module.run(targs)  # type: ignore[attr-defined]
    except (FileNotFoundError, ValueError) as exc:  # a bad --model, capture folder or option value
        log.error("bench %s: %s", args.target, exc)
        return 2
    if targs.json:
        print(json.dumps(result))
    else:
        width = max(len(k) for k in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return 0
