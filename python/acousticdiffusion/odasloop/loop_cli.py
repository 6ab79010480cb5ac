"""``acousticdiffusion odas-loop``: closed-loop trials with a real odaslive; Table VI with ``--all``.

```bash
acousticdiffusion odas-loop --scene caller_only --seed 0            # runtime and ODAS-goal baseline
acousticdiffusion odas-loop --all --out runs/odas-loop               # every shipped scene x its seeds
acousticdiffusion odas-loop --table runs/odas-loop                   # Table VI from trials already run
```

Each trial writes ``<out>/<scene>/seed<k>/<controller>/``: ``trial.json`` (every number, the poses,
the tracks), ``trial.png``, ``odas.cfg`` (our profile), ``odaslive.log``, the recorded ODAS streams
as replayable capture folders (``odas-run<i>/``) and, for the runtime, its config, log and run log.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from acousticdiffusion import atomic

if TYPE_CHECKING:
    from acousticdiffusion.odasloop.trial import TrialSettings

log = logging.getLogger(__name__)


def energy_pair(text: str) -> tuple[float, float]:
    """``ACTIVE,INACTIVE`` for ``--odas-energy``, checked as the profile checks it."""
    from acousticdiffusion.odasloop.array import check_energy_mu

    try:
        return check_energy_mu(tuple(text.split(",")), "--odas-energy")  # type: ignore[arg-type]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (e.g. 0.3,0.15)") from None


def probation_pair(text: str) -> tuple[int, float]:
    """``HOPS,THRESHOLD`` for ``--odas-probation``, checked as the profile checks it."""
    from acousticdiffusion.odasloop.array import check_probation

    try:
        return check_probation(tuple(text.split(",")), "--odas-probation")  # type: ignore[arg-type]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (e.g. 5,0.8)") from None


def array_side(text: str) -> float:
    """Metres for ``--array-side``, checked as ``ArrayGeometry`` checks it."""
    from acousticdiffusion.odasloop.array import ArrayGeometry

    try:
        return ArrayGeometry(side_m=float(text)).side_m
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--array-side {text!r}: {exc}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", action="append", default=[], help="a shipped scene name or a scene TOML file (repeatable)")
    parser.add_argument("--all", action="store_true", help="every shipped scene with its own seeds")
    parser.add_argument("--seed", type=int, action="append", default=None, help="seed(s) (default: the scene's seeds with --all, else 0)")
    parser.add_argument("--controller", choices=("both", "runtime", "odas-goal"), default="both")
    parser.add_argument("--pace", choices=("realtime", "lockstep"), default="realtime",
                        help="realtime: blocks when a microphone would deliver them (late hops reported); "
                             "lockstep: the next block as soon as odaslive answered the last")
    parser.add_argument("--duration", type=float, default=0.0, help="seconds (default: the scene's)")
    parser.add_argument("--policy", default=None,
                        help="policy folder or shipped model name the runtime loads (default: the runtime's, robot.toml [runtime] policy)")
    parser.add_argument("--recognizer", default=None,
                        help="recognizer checkpoint folder or shipped model name the runtime loads, e.g. recognizer/embedded "
                        "(default: the runtime's, robot.toml [runtime] recognizer)")
    parser.add_argument("--out", type=Path, default=Path("runs/odas-loop"))
    parser.add_argument("--table", type=Path, default=None, metavar="DIR",
                        help="only write Table VI (table6.md, table6.json) from the trial.json files under DIR")
    parser.add_argument("--kill-odas-at", type=float, default=0.0, metavar="S",
                        help="kill odaslive once at loop time S (to see a crash survived and counted)")
    parser.add_argument("--skip-done", action="store_true", help="skip trials whose trial.json exists (resume --all)")
    parser.add_argument("--foxglove", nargs="?", const=8765, default=None, type=int, metavar="PORT",
                        help="the runtime serves a live Foxglove view on --foxglove-host:PORT (default 8765; trials run one "
                             "after the other, each its own server)")
    parser.add_argument("--foxglove-host", default="127.0.0.1", help="address the Foxglove server binds (default 127.0.0.1)")
    parser.add_argument("--mcap", action="store_true", help="the runtime records each trial as MCAP: <trial>/run/run.mcap")
    parser.add_argument("--odas-energy", type=energy_pair, default=None,
                        metavar="ACTIVE,INACTIVE",
                        help="SST energy model of our odaslive profile: mean potential energy of an active source "
                             "and of noise (default: the profile's 0.3,0.15; lower tracks quieter callers, and more noise)")
    parser.add_argument("--odas-probation", type=probation_pair, default=None, metavar="HOPS,THRESHOLD",
                        help="SST probation of a new track in our odaslive profile: hops before it is confirmed and "
                             "the mean source probability it needs (default: the profile's 5,0.8)")
    parser.add_argument("--array-side", type=array_side, default=None, metavar="M",
                        help="side of the robot's square 4-mic array in metres, for the room renderer and the odaslive "
                             "profile alike (default: the ReSpeaker-size 0.0646; for screens, docs/odas.md)")


def runtime_args(args: argparse.Namespace) -> tuple[str, ...]:
    """The runtime's Foxglove / MCAP options (``acousticdiffusion run --foxglove PORT --mcap``)."""
    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        raise ValueError(f"--foxglove {args.foxglove}: expected a TCP port 0-65535 (0: a free one)")
    out: tuple[str, ...] = ()
    if args.foxglove is not None:
        out += ("--foxglove", str(args.foxglove), "--foxglove-host", args.foxglove_host)
    return out + (("--mcap",) if args.mcap else ())


def write_table(root: Path) -> Path:
    from acousticdiffusion.odasloop.table import comparison, load_results, markdown, totals

    results = load_results(root)
    if not results:
        raise FileNotFoundError(f"no trial.json under {root}")
    atomic.write_json(root / "table6.json", {"comparison": comparison(results), "totals": totals(results)})
    return atomic.write_text(root / "table6.md", markdown(results))


def trial_settings(args: argparse.Namespace, controller: str, seed: int, extra: tuple[str, ...]) -> TrialSettings:
    """One trial's settings from the command line."""
    from acousticdiffusion.odasloop.array import ArrayGeometry
    from acousticdiffusion.odasloop.trial import TrialSettings

    optional: dict[str, Any] = {}
    if args.odas_energy:
        optional["odas_energy_mu"] = args.odas_energy
    if args.odas_probation:
        optional["odas_probation"] = args.odas_probation
    if args.array_side is not None:
        optional["geometry"] = ArrayGeometry(side_m=args.array_side)
    return TrialSettings(controller=controller, pace=args.pace, seed=seed, duration_s=args.duration,
                         policy=args.policy, recognizer=args.recognizer, kill_odas_at_s=args.kill_odas_at, runtime_args=extra,
                         **optional)


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion.odasloop.odaslive import OdasDied, OdasliveMissing, find_odaslive
    from acousticdiffusion.odasloop.plots import plot_trial
    from acousticdiffusion.odasloop.scene import resolve_scene, shipped_scenes
    from acousticdiffusion.odasloop.score import summary_row
    from acousticdiffusion.odasloop.trial import run_trial
    from acousticdiffusion.tomlconfig import ConfigError

    if args.table is not None:
        try:
            print(write_table(args.table).read_text())
        except FileNotFoundError as exc:
            log.error("%s", exc)
            return 2
        return 0
    names = shipped_scenes() if args.all else args.scene
    if not names:
        log.error("give --scene NAME (shipped: %s) or --all", ", ".join(shipped_scenes()))
        return 2
    from acousticdiffusion.errors import ModelNotFoundError
    from acousticdiffusion.resources import check_models

    try:  # before any trial: the trial's runtime would exit at once
        check_models("odas-loop", {"--policy": args.policy, "--recognizer": args.recognizer})
        extra = runtime_args(args)
        binary = find_odaslive()
        scenes = [resolve_scene(n) for n in names]
    except (OdasliveMissing, ConfigError, ValueError, ModelNotFoundError) as exc:
        log.error("%s", exc)
        return 2
    controllers = ("runtime", "odas-goal") if args.controller == "both" else (args.controller,)
    for scene in scenes:
        seeds = args.seed if args.seed is not None else (list(scene.seeds) if args.all else [0])
        for seed in seeds:
            for ctl in controllers:
                folder = args.out / scene.name / f"seed{seed}" / ctl
                if args.skip_done and (folder / "trial.json").is_file():
                    continue
                settings = trial_settings(args, ctl, seed, extra)
                t0 = time.monotonic()
                try:
                    res = run_trial(scene, settings, folder, binary)
                except (OdasDied, RuntimeError, ValueError, OSError) as exc:
                    log.error("%s seed %d %s: %s", scene.name, seed, ctl, exc)
                    return 1
                plot_trial(res, folder / "trial.png")
                row = summary_row(res)
                print(f"{scene.name} seed {seed} {ctl}: {json.dumps(row)}; render {res['render_cpu_s_per_audio_s']:.3f} "
                      f"CPU s per audio s; late hops {res['pacing']['late_hops']} of {res['pacing']['hops']}; "
                      f"{time.monotonic() - t0:.0f} s -> {folder}", flush=True)
    if args.all or len(scenes) * len(controllers) > 1:
        print(f"Table VI: {write_table(args.out)}")
    return 0
