"""``acousticdiffusion odas-emulate``: replay an ODAS capture to a listener, as ODAS would."""

from __future__ import annotations

import argparse
import logging

from acousticdiffusion.odas.captures import resolve_capture
from acousticdiffusion.odas.emulate import EmulatorSettings, ReplayCapture, emulate

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    d = EmulatorSettings()
    parser.add_argument("capture", help="capture folder, or a scene name under the shared odas-captures folder")
    parser.add_argument("--host", default=d.host, help=f"listener host (default {d.host})")
    parser.add_argument("--ssl-port", type=int, default=d.ssl_port, help="SSL port, -1 to skip (default %(default)s)")
    parser.add_argument("--sst-port", type=int, default=d.sst_port, help="SST port, -1 to skip (default %(default)s)")
    parser.add_argument("--separated-port", type=int, default=d.separated_port,
                        help="separated-audio port, -1 to skip (default %(default)s)")
    parser.add_argument("--speed", type=float, default=d.speed,
                        help="1 = real time (125 hops/s), 0 = as fast as possible (default %(default)s)")
    parser.add_argument("--hop-size", type=int, default=d.hop_size, help="ODAS hop in samples (default %(default)s)")
    parser.add_argument("--sample-rate", type=float, default=d.sample_rate, help="Hz (default %(default)s)")
    parser.add_argument("--wait", type=float, default=d.connect_timeout,
                        help="seconds to keep retrying while nobody listens (default 0: fail at once, like ODAS)")
    parser.add_argument("--reconnect-at", type=int, action="append", default=[], metavar="HOP",
                        help="close and reopen every socket before this hop (repeatable)")
    parser.add_argument("--max-hops", type=int, default=0, help="stop after this many hops (0: all)")


def run(args: argparse.Namespace) -> int:
    folder = resolve_capture(args.capture)
    settings = EmulatorSettings(
        host=args.host,
        ssl_port=args.ssl_port,
        sst_port=args.sst_port,
        separated_port=args.separated_port,
        speed=args.speed,
        hop_size=args.hop_size,
        sample_rate=args.sample_rate,
        connect_timeout=args.wait,
        reconnect_at=tuple(args.reconnect_at),
        max_hops=args.max_hops,
    )
    capture = ReplayCapture.load(folder, hop_size=args.hop_size)
    try:
        report = emulate(capture, settings)
    except ConnectionError as exc:
        log.error("%s (is the listener running on %s?)", exc, args.host)
        return 1
    log.warning("sent %d hops (%d bytes, %d connection(s)) in %.2f s",
                report.hops, report.bytes_sent, report.connections, report.elapsed_s)
    return 0
