"""``acousticdiffusion odas-emulate``: replay an ODAS capture to a listener, as ODAS would, or (``--simulate
SEED``) stream a simulated scene whose ODAS output follows a simulated robot driving the published paths."""

from __future__ import annotations

import argparse
import logging

from acousticdiffusion.odas.captures import resolve_capture
from acousticdiffusion.odas.emulate import EmulatorSettings, ReplayCapture, emulate

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    d = EmulatorSettings()
    parser.add_argument("capture", nargs="?", help="capture folder, or a scene name under the shared odas-captures folder")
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
    sim = parser.add_argument_group("closed-loop simulation (instead of a capture)")
    sim.add_argument("--simulate", type=int, metavar="SEED", default=None,
                     help="stream a simulated scene whose ODAS output follows a simulated robot driven by the published paths")
    sim.add_argument("--caller", choices=("female", "male", "none"), default="female", help="the scene's caller voice")
    sim.add_argument("--competing", action="store_true", help="add a competing calm speaker")
    sim.add_argument("--duration", type=float, default=30.0, help="seconds of simulated scene (default %(default)s)")
    sim.add_argument("--odom-port", type=int, default=9100, help="UDP port the runtime takes odometry on (default %(default)s)")
    sim.add_argument("--obstacle-port", type=int, default=-1,
                     help="UDP port the runtime takes occupancy grids on ([obstacles]); the simulated 2-D lidar's grid is "
                     "sent there every 0.1 s (default -1: no lidar)")
    sim.add_argument("--path-port", type=int, default=9101, help="UDP port the runtime publishes paths to (default %(default)s)")
    sim.add_argument("--truth-out", default=None, help="write the scene, the robot's poses and the received plans here (JSON)")


def _simulate(args: argparse.Namespace, settings: EmulatorSettings) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.scenes.library import get_library
    from acousticdiffusion.closedloop.follower import PathFollower
    from acousticdiffusion.closedloop.robot import SimulatedRobot
    from acousticdiffusion.closedloop.world import ClosedLoopWorld, make_scene

    cfg = SynthConfig.from_toml(default_config_path())
    library = get_library(cfg.library, "val")
    scene = make_scene(cfg, library, args.simulate, None if args.caller == "none" else args.caller, args.competing)
    world = ClosedLoopWorld(scene, library, cfg, with_audio=args.separated_port >= 0)
    robot = SimulatedRobot(world, PathFollower(), (args.host, args.odom_port), (args.host, args.path_port), args.duration,
                           grid_addr=(args.host, args.obstacle_port) if args.obstacle_port >= 0 else None)
    try:
        report = emulate(robot.hops(), settings, robot.streams)
    except ConnectionError as exc:
        log.error("%s (is the runtime listening on %s?)", exc, args.host)
        return 1
    finally:
        robot.close()
        if args.truth_out:
            atomic.write_json(args.truth_out, robot.truth())
    log.warning("simulated %.1f s (%d hops, %d plans received, %d hops blocked by obstacles, %d lidar grids sent) in %.2f s",
                world.t, report.hops, len(robot.received), world.blocked_hops, robot.grids_sent, report.elapsed_s)
    return 0


def run(args: argparse.Namespace) -> int:
    settings = EmulatorSettings(
        host=args.host, ssl_port=args.ssl_port, sst_port=args.sst_port, separated_port=args.separated_port,
        speed=args.speed, hop_size=args.hop_size, sample_rate=args.sample_rate, connect_timeout=args.wait,
        reconnect_at=tuple(args.reconnect_at), max_hops=args.max_hops)
    if args.simulate is not None:
        return _simulate(args, settings)
    if not args.capture:
        log.error("give a capture folder (or scene name), or --simulate SEED")
        return 2
    folder = resolve_capture(args.capture)
    capture = ReplayCapture.load(folder, hop_size=args.hop_size)
    try:
        report = emulate(capture, settings)
    except ConnectionError as exc:
        log.error("%s (is the listener running on %s?)", exc, args.host)
        return 1
    log.warning("sent %d hops (%d bytes, %d connection(s)) in %.2f s",
                report.hops, report.bytes_sent, report.connections, report.elapsed_s)
    return 0
