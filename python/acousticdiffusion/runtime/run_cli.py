"""``acousticdiffusion run``: the robot runtime (ODAS + odometry in, paths out) until Ctrl-C / SIGTERM.

SIGTERM and SIGINT are handled from the first line of ``run``: while the runtime starts (config,
sockets, loading the models) they abort the start cleanly, with a message and exit code 0; once it
runs they stop it (the run log is closed and the latency summary printed). Exit code 2: a config
value that cannot be honoured (bad value, a port that cannot be bound), named with its key.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
from pathlib import Path
from types import FrameType
from typing import Any

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, default=None, help="runtime TOML (default: built-in defaults = configs/robot.toml)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds (default: run until stopped)")
    parser.add_argument("--run-dir", type=Path, default=None, help="run log folder (default: <log_dir>/<date-time>)")
    parser.add_argument("--no-audio-log", action="store_true", help="do not record separated audio in the run log")
    from acousticdiffusion.runtime.viz import options as viz

    viz.add_arguments(parser, "the run log folder")


class StartupInterrupted(BaseException):
    """SIGTERM or SIGINT arrived before the runtime ran (a BaseException, like KeyboardInterrupt, so
    that no ``except Exception`` on the way swallows it)."""


class StopSignals:
    """SIGTERM / SIGINT handling for one ``run``: before ``service`` is set they raise
    ``StartupInterrupted`` (wherever start-up is, e.g. loading a model); after, they stop the service.
    ``restore()`` puts the previous handlers back."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self) -> None:
        self.service: Any = None
        self.received: str | None = None
        self.phase = "starting"
        self._previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.received is None
        self.received = signal.Signals(signum).name
        if self.service is not None:
            self.service.stop()
        elif first:  # a second signal while start-up unwinds changes nothing
            raise StartupInterrupted(self.received)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def run(args: argparse.Namespace) -> int:
    signals = StopSignals()
    service = None
    try:
        signals.phase = "importing the runtime"
        from acousticdiffusion import _core
        from acousticdiffusion.runtime.config import RuntimeConfig
        from acousticdiffusion.runtime.service import RuntimeService
        from acousticdiffusion.runtime.viz import options as viz
        from acousticdiffusion.tomlconfig import ConfigError

        signals.phase = "reading the config"
        try:
            cfg = RuntimeConfig.from_toml(args.config) if args.config else RuntimeConfig()
            signals.phase = "binding the ports and loading the models"
            try:
                sink = viz.make_sink(args)  # None (and no Foxglove import) without --foxglove / --mcap
            except ValueError as exc:  # a Foxglove port that cannot be bound, or no viz extra
                log.error("%s", exc)
                return 2
            service = RuntimeService(cfg, run_dir=args.run_dir, record_audio=not args.no_audio_log, observer=sink)
            folder = service.runlog.folder if service.runlog is not None else None
            mcap = viz.mcap_path(args, folder)
            if sink is not None and mcap is not None:
                sink.record(mcap, {"source": "acousticdiffusion run", "run_log": str(folder or "")})
        except (ConfigError, _core.OdasConfigError, _core.OdasBindError) as exc:
            log.error("%s", exc)
            return 2
        except (OSError, RuntimeError, ValueError) as exc:
            if service is not None:  # e.g. --mcap that cannot be written: nothing may stay bound
                service.close()
            log.error("cannot start the runtime: %s", exc)
            return 1
        signals.service = service
        if signals.received:  # a signal between the end of start-up and the line above
            service.stop()
        log.info("listening: %s", service.ports())
        try:
            summary = service.run(args.duration)
        except KeyboardInterrupt:
            service.close()
            summary = service.latency_summary()
        if signals.received:
            log.info("stopped by %s", signals.received)
        print(json.dumps(summary, indent=1))
        return 0
    except StartupInterrupted as exc:
        if service is not None:
            service.close()
        log.warning("%s while %s: stopped before the runtime ran (nothing was published)", exc, signals.phase)
        return 0
    finally:
        signals.restore()
