"""``--foxglove [PORT]`` and ``--mcap [PATH]`` for the commands that run the core (run, replay, demo,
odas-loop), and the sink they ask for. The Foxglove SDK is imported only when one of them is given.

``--foxglove`` alone serves on 127.0.0.1:8765 (``--foxglove 0``: a free port, logged); ``--mcap``
alone writes ``run.mcap`` in the command's output folder (the run log's folder for ``run``).
"""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from acousticdiffusion.runtime.viz.sink import FoxgloveSink

DEFAULT_PORT = 8765
MCAP_NAME = "run.mcap"
INSTALL_HINT = "pip install 'acousticdiffusion[viz]'"


def port_number(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"--foxglove {text!r}: expected a TCP port 0-65535 (0: a free one)")
    return port


def add_arguments(parser: argparse.ArgumentParser, mcap_default: str) -> None:
    """``mcap_default`` says where ``--mcap`` without a path writes (for the help text)."""
    parser.add_argument("--foxglove", nargs="?", const=DEFAULT_PORT, default=None, type=port_number, metavar="PORT",
                        help=f"serve a live Foxglove view over WebSocket on --foxglove-host:PORT (default port {DEFAULT_PORT}; "
                             f"needs the viz extra: {INSTALL_HINT})")
    parser.add_argument("--foxglove-host", default="127.0.0.1",
                        help="address the Foxglove server binds (default 127.0.0.1: this machine only)")
    parser.add_argument("--mcap", nargs="?", const="", default=None, metavar="PATH",
                        help=f"record the run as MCAP (Foxglove schemas) to PATH (default {mcap_default}/{MCAP_NAME})")


def wanted(args: argparse.Namespace) -> bool:
    return args.foxglove is not None or args.mcap is not None


def mcap_path(args: argparse.Namespace, folder: Path | None) -> Path | None:
    """The MCAP file ``args`` ask for (None: none); ``folder`` is the default's folder."""
    if args.mcap is None:
        return None
    if args.mcap:
        return Path(args.mcap)
    if folder is None:
        raise ValueError("--mcap without a path needs a run folder (give --mcap PATH, --run-dir or [runtime] log_dir)")
    return folder / MCAP_NAME


def require_viz() -> None:
    missing = [name for name in ("foxglove", "mcap") if importlib.util.find_spec(name) is None]
    if missing:
        raise ValueError(f"--foxglove / --mcap need {' and '.join(missing)}: {INSTALL_HINT}")


def make_sink(args: argparse.Namespace, truth: Callable[[float], float | None] | None = None) -> FoxgloveSink | None:
    """The sink for ``--foxglove`` (its server started) or ``--mcap`` (record it with ``sink.record``);
    None (and nothing imported) when neither was given. A port that cannot be served or a missing
    viz extra: ``ValueError`` naming the option."""
    if not wanted(args):
        return None
    require_viz()
    from acousticdiffusion.runtime.viz.sink import FoxgloveSink

    try:
        return FoxgloveSink(port=args.foxglove, host=args.foxglove_host, truth=truth)
    except RuntimeError as exc:  # the SDK's FoxgloveError, e.g. the port is in use
        raise ValueError(f"--foxglove {args.foxglove} on {args.foxglove_host}: cannot serve ({exc})") from None
