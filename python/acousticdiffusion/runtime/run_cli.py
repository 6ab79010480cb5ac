"""``acousticdiffusion run``: the robot runtime (ODAS + odometry in, paths out) until Ctrl-C / SIGTERM."""

from __future__ import annotations

import argparse
import json
import logging
import signal
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, default=None, help="runtime TOML (default: built-in defaults = configs/robot.toml)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds (default: run until stopped)")
    parser.add_argument("--run-dir", type=Path, default=None, help="run log folder (default: <log_dir>/<date-time>)")
    parser.add_argument("--no-audio-log", action="store_true", help="do not record separated audio in the run log")


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.runtime.service import RuntimeService
    from acousticdiffusion.tomlconfig import ConfigError

    try:
        cfg = RuntimeConfig.from_toml(args.config) if args.config else RuntimeConfig()
    except ConfigError as exc:
        log.error("%s", exc)
        return 2
    try:
        service = RuntimeService(cfg, run_dir=args.run_dir, record_audio=not args.no_audio_log)
    except (OSError, RuntimeError, ValueError) as exc:
        log.error("cannot start the runtime: %s", exc)
        return 1
    signal.signal(signal.SIGTERM, lambda *_: service.stop())
    log.info("listening: %s", service.ports())
    try:
        summary = service.run(args.duration)
    except KeyboardInterrupt:
        service.close()
        summary = service.latency_summary()
    print(json.dumps(summary, indent=1))
    return 0
