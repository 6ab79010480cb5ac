"""Command-line entry point: ``acousticdiffusion <command> ...``.

Each command lives in its own module that exposes ``add_arguments(parser)`` and ``run(args) -> int``.
Only the module of the command being run is imported, so ``acousticdiffusion --help`` is fast, the
robot runtime never pulls in training dependencies, and one broken command cannot break the others.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

# command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("acousticdiffusion.demo", "run the end-to-end demo (runtime + emulated ODAS + simulated robot) and write a report"),
    "field-demo": ("acousticdiffusion.field_demo", "the belief field alone: triangulate a caller from bearings while driving sideways"),
    "bench": ("acousticdiffusion.bench.cli", "run a benchmark and print one JSON object"),
    "fit-recognizer": ("acousticdiffusion.recognizer.fit.cli", "fit the recognizer heads and thresholds, write a checkpoint"),
    "recognizer-report": ("acousticdiffusion.recognizer.fit.report_cli", "speech gate, distress and latency on the real-ODAS corpus's tracks"),
    "fit-recognition-model": ("acousticdiffusion.dataset.recognition_cli", "fit the dataset's real-ODAS recognition model on the corpus"),
    "odas-loop": ("acousticdiffusion.odasloop.loop_cli", "closed-loop trials with a real odaslive (runtime vs ODAS-goal); Table VI"),
    "odas-corpus": ("acousticdiffusion.odasloop.corpus_cli", "record the labelled corpus of real odaslive output (resumable)"),
    "emulated-corpus": ("acousticdiffusion.closedloop.corpus_cli", "write the emulator's own labelled separated tracks as a corpus (resumable)"),
    "odas-emulate": ("acousticdiffusion.closedloop.emulate_cli", "replay an ODAS capture to a listener over TCP, as ODAS would"),
    "synth": ("acousticdiffusion.dataset.synth_cli", "synthesize a train or val split of training windows (sharded, resumable)"),
    "sim-fit": ("acousticdiffusion.sim.fit_cli", "fit the DoA simulator to the real ODAS captures and write the report"),
    "train": ("acousticdiffusion.pipeline.train_cli", "train the diffusion policy on a synthesized dataset (resumable)"),
    "distill": ("acousticdiffusion.pipeline.distill_cli", "distill an exported policy into a one-step student (resumable)"),
    "export": ("acousticdiffusion.pipeline.export_cli", "export a trained policy to ONNX for the torch-free runtime"),
    "evaluate-policy": ("acousticdiffusion.pipeline.evaluate_cli", "offline Tables II and III of exported policies on a val split"),
    "diagnose-policy": ("acousticdiffusion.pipeline.diagnose_cli", "where a policy's end-point bearing error comes from"),
    "eval": ("acousticdiffusion.eval.cli", "regenerate the paper's tables II-V (offline and closed loop) and plots"),
    "run": ("acousticdiffusion.runtime.run_cli", "the robot runtime: ODAS + odometry in, a path out every replanning cycle"),
    "replay": ("acousticdiffusion.runtime.replay_cli", "run the runtime loop offline over an ODAS capture or a recorded run"),
    "export-mcap": ("acousticdiffusion.runtime.viz.export_cli", "convert a run log to MCAP for Foxglove (belief, tracks, paths, holds)"),
    "config": ("acousticdiffusion.config_cli", "print or copy a shipped default config (robot, synth, field, policy)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser; only ``command``'s module is imported (to add its arguments)."""
    parser = argparse.ArgumentParser(
        prog="acousticdiffusion",
        description="AcousticDiffusion: find a person calling for help from ODAS bearings, a semantic "
        "audio recognizer, a Bayesian BEV belief field and a diffusion policy.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        if name == command:
            module = importlib.import_module(module_name)
            module.add_arguments(cmd)
            cmd.set_defaults(_module=module)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("acousticdiffusion").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    try:
        return int(args._module.run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
