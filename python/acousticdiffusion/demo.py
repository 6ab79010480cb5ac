"""``acousticdiffusion demo``: the whole loop end to end, on one machine, with the shipped models.

Two processes talk over loopback exactly as on the robot: ``acousticdiffusion run`` (the runtime:
ODAS listener, recognizer, belief field, ONNX policy, path publisher) and ``acousticdiffusion
odas-emulate --simulate SEED`` (a simulated scene whose ODAS output is streamed over TCP like
``odaslive``, and a simulated robot that follows the published paths and sends odometry). When the
scene ends the runtime is stopped, its run log is replayed offline (which must reproduce every path
bit for bit and gives the last belief), and the report is written: ``report.md``, ``demo.png``
(belief and driven path, bearing error and distance over time), ``metrics.json`` and, with the viz
extra installed, ``run.mcap`` (the replay recorded for Foxglove, with the caller's true bearing).
``--foxglove [PORT]``: the runtime serves the live Foxglove view while the scene runs (the address
is printed; the scene starts ``--foxglove-wait`` seconds later, time to connect).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import math
import os
import signal
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.angles import wrap

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/demo"), help="report folder (default: runs/demo)")
    parser.add_argument("--seed", type=int, default=11, help="scene seed (default %(default)s)")
    parser.add_argument("--caller", choices=("female", "male", "none"), default="female")
    parser.add_argument("--competing", action="store_true", help="add a competing calm speaker")
    parser.add_argument("--duration", type=float, default=30.0, help="seconds of simulated scene (default %(default)s)")
    parser.add_argument("--policy", default=None,
                        help="exported policy folder or shipped model name (default: the runtime's, robot.toml [runtime] policy)")
    parser.add_argument("--recognizer", default=None,
                        help="recognizer checkpoint folder or shipped model name, e.g. recognizer/embedded "
                        "(default: the runtime's, robot.toml [runtime] recognizer)")
    from acousticdiffusion.runtime.viz.options import DEFAULT_PORT, port_number

    parser.add_argument("--foxglove", nargs="?", const=DEFAULT_PORT, default=None, type=port_number, metavar="PORT",
                        help=f"live Foxglove view from the runtime on --foxglove-host:PORT (default port {DEFAULT_PORT}; 0: a free one)")
    parser.add_argument("--foxglove-host", default="127.0.0.1", help="address the Foxglove server binds (default 127.0.0.1)")
    parser.add_argument("--foxglove-wait", type=float, default=10.0,
                        help="with --foxglove: seconds between the address being shown and the scene starting (default 10)")


def free_ports(n: int, kind: int = socket.SOCK_STREAM) -> list[int]:
    socks = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, kind)
        s.bind(("127.0.0.1", 0))
        socks.append(s)
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def demo_policy(policy: str | None) -> str:
    """The policy the demo runs: ``policy``, or the runtime's default."""
    if policy is not None:
        return policy
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.config import RuntimeConfig

    return RuntimeConfig.from_toml(shipped_config("robot")).runtime.policy


def runtime_config(out: Path, tcp: list[int], udp: list[int], policy: str, grid_port: int | None = None,
                   recognizer: str | None = None) -> Path:
    """The runtime's robot.toml for the demo: loopback ports, no run-log folder of its own; with
    ``grid_port`` an ``[obstacles]`` UDP source (the simulated lidar); with ``recognizer`` that
    checkpoint instead of the runtime's default."""
    ssl, sst, sep, post = tcp
    odom, path = udp
    rec = "" if recognizer is None else f"recognizer = {json.dumps(recognizer)}\n"
    text = (f'[runtime]\npolicy = {json.dumps(policy)}\n{rec}log_dir = ""\nstatus_every_s = 5.0\n\n'
            f'[odometry]\ntransport = "udp"\nport = {odom}\n\n[publish]\ntransport = "udp"\nport = {path}\n\n'
            f'[odas_listener]\nssl_port = {ssl}\nsst_port = {sst}\nseparated_port = {sep}\npostfiltered_port = {post}\n')
    if grid_port is not None:
        text += f'\n[obstacles]\ntransport = "udp"\nport = {grid_port}\n'
    return atomic.write_text(out / "robot.toml", text)


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "acousticdiffusion.cli", *args]


def fresh_run_dir(out: Path) -> Path:
    """``out/run`` for a new run log; the last demo's run moves to ``out/run.previous`` (a run log is
    never appended to, and only the generation before that is dropped)."""
    run_dir = out / "run"
    if run_dir.exists():
        previous = out / "run.previous"
        if previous.exists():
            shutil.rmtree(previous)
        run_dir.rename(previous)
    return run_dir


def run_demo(args: argparse.Namespace) -> dict[str, Any]:
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    tcp = free_ports(4)
    udp = free_ports(3, socket.SOCK_DGRAM)  # odometry, paths, lidar grids
    grid_port = udp[2]
    cfg_path = runtime_config(out, tcp, udp[:2], demo_policy(args.policy), grid_port, args.recognizer)
    run_dir = fresh_run_dir(out)
    env = dict(os.environ)
    rt_log = (out / "runtime.log").open("w")
    foxglove = [] if args.foxglove is None else ["--foxglove", str(args.foxglove), "--foxglove-host", args.foxglove_host]
    runtime = subprocess.Popen(_cmd("run", "--config", str(cfg_path), "--run-dir", str(run_dir), *foxglove), stdout=rt_log,
                               stderr=subprocess.STDOUT, env=env)
    try:
        if args.foxglove is not None:
            address = foxglove_address(out / "runtime.log", runtime)
            log.info("Foxglove live view at %s (open a Foxglove WebSocket connection; layout: %s); the scene starts in "
                     "%.0f s", address, Path(__file__).parent / "runtime" / "viz" / "layout.json", args.foxglove_wait)
            time.sleep(args.foxglove_wait)
        emu = subprocess.run(_cmd("odas-emulate", "--simulate", str(args.seed), "--caller", args.caller,
                                  *(["--competing"] if args.competing else []), "--duration", str(args.duration),
                                  "--ssl-port", str(tcp[0]), "--sst-port", str(tcp[1]), "--separated-port", str(tcp[2]),
                                  "--odom-port", str(udp[0]), "--path-port", str(udp[1]), "--wait", "120",
                                  "--obstacle-port", str(grid_port),
                                  "--truth-out", str(out / "truth.json")),
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        (out / "emulator.log").write_text(emu.stdout)
        if emu.returncode != 0:
            raise RuntimeError(f"the emulator failed (exit {emu.returncode}); see {out / 'emulator.log'}:\n{emu.stdout[-2000:]}")
    finally:
        runtime.send_signal(signal.SIGTERM)
        try:
            runtime.wait(timeout=30)
        except subprocess.TimeoutExpired:
            runtime.kill()
        rt_log.close()
    if runtime.returncode not in (0, -signal.SIGTERM):
        raise RuntimeError(f"the runtime exited with {runtime.returncode}; see {out / 'runtime.log'}")
    return report(out, run_dir)


def foxglove_address(runtime_log: Path, runtime: subprocess.Popen, timeout_s: float = 120.0) -> str:  # type: ignore[type-arg]
    """The ws:// address the runtime's Foxglove server logged (it binds before the models load)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for line in runtime_log.read_text().splitlines():
            if "Foxglove: open a Foxglove WebSocket connection to " in line:
                return line.split(" connection to ", 1)[1].split(" ", 1)[0]
        if runtime.poll() is not None:
            break
        time.sleep(0.1)
    raise RuntimeError(f"the runtime did not start its Foxglove server; see {runtime_log}")


def caller_bearing(truth: dict[str, Any]) -> Any:
    """t -> the simulated caller's bearing in the robot frame at the robot's pose then (None before
    the first pose or without a caller), for the MCAP's truth channel."""
    callers = [s for s in truth["scene"]["sources"] if s["role"] == "caller"]
    poses = np.asarray(truth["poses"], dtype=np.float64).reshape(-1, 4)
    if not callers or not len(poses):
        return None
    cx, cy = callers[0]["x"], callers[0]["y"]

    def bearing(t: float) -> float | None:
        i = int(np.searchsorted(poses[:, 0], t + 1e-9)) - 1
        return None if i < 0 else _bearing_to(poses[i, 1:].tolist(), cx, cy)

    return bearing


def _bearing_to(pose: list[float], x: float, y: float) -> float:
    return wrap(math.atan2(y - pose[1], x - pose[0]) - pose[2])


def report(out: Path, run_dir: Path) -> dict[str, Any]:
    from acousticdiffusion.runtime.replay_cli import replay_run_log
    from acousticdiffusion.runtime.runlog import read_plans

    truth = json.loads((out / "truth.json").read_text())
    latency = json.loads((run_dir / "latency.json").read_text())
    meta = json.loads((run_dir / "meta.json").read_text())
    mcap = None
    if all(importlib.util.find_spec(m) is not None for m in ("foxglove", "mcap")):  # the viz extra: record for Foxglove
        from acousticdiffusion.runtime.viz.export_cli import export_run_log

        rep = export_run_log(run_dir, out / "run.mcap", truth=caller_bearing(truth), force=True, replay_out=out / "replay")
        mcap = rep.pop("mcap")
    else:
        log.warning("no run.mcap: foxglove-sdk is not installed (pip install 'acousticdiffusion[viz]')")
        rep = replay_run_log(run_dir, out / "replay")
    callers = [s for s in truth["scene"]["sources"] if s["role"] == "caller"]
    plans = read_plans(run_dir)
    poses = np.asarray(truth["poses"], dtype=np.float64)  # (t, x, y, yaw)
    rows = []
    for p in plans:
        if p["type"] != "path" or not callers:
            continue
        end = p["path"][-1]
        moved = math.hypot(*end) >= 0.05
        err = abs(math.degrees(wrap(math.atan2(end[1], end[0]) - _bearing_to(p["pose"], callers[0]["x"], callers[0]["y"])))) if moved else 180.0
        rows.append((p["t"], err))
    dist = np.hypot(poses[:, 1] - callers[0]["x"], poses[:, 2] - callers[0]["y"]) if callers else np.zeros(len(poses))
    errs = np.array([e for _, e in rows])
    metrics = {
        "policy": meta.get("policy"), "recognizer": meta.get("recognizer"),
        "scene": truth["scene"], "duration_s": float(poses[-1, 0]) if len(poses) else 0.0,
        "plans": sum(p["type"] != "hold" for p in plans), "holds": sum(p["type"] == "hold" for p in plans),
        "mean_bearing_error_deg": float(errs.mean()) if errs.size else None,
        "within_30deg": float(np.mean(errs <= 30.0)) if errs.size else None,
        "start_distance_m": float(dist[0]) if callers else None, "final_distance_m": float(dist[-1]) if callers else None,
        "min_distance_m": float(dist.min()) if callers else None, "distance_driven_m": truth["distance_m"],
        "blocked_hops": truth["blocked_hops"], "latency": latency, "replay": rep, "mcap": mcap,
    }
    png = plot_demo(out / "demo.png", truth, plans, rows, dist, poses)
    atomic.write_json(out / "metrics.json", metrics)
    atomic.write_text(out / "report.md", markdown(metrics, png.name))
    return metrics


def plot_demo(path: Path, truth: dict, plans: list[dict], rows: list[tuple[float, float]], dist: np.ndarray,
              poses: np.ndarray) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from acousticdiffusion.closedloop.follower import to_odom

    fig, axes = plt.subplots(1, 3, figsize=(17, 5.6), gridspec_kw={"width_ratios": [1.2, 1, 1.1]})
    ax = axes[0]
    for o in truth["scene"]["obstacles"]:
        ax.add_patch(plt.Circle((o["x"], o["y"]), o["radius"], color="0.6"))
    colors = {"caller": "tab:green", "competing": "tab:orange", "distractor": "tab:red"}
    for s in truth["scene"]["sources"]:
        ax.plot(s["x"], s["y"], "*", ms=16, color=colors.get(s["role"], "k"), mec="k", label=f"{s['role']} ({s['cls']})")
    ax.plot(poses[:, 1], poses[:, 2], "-", color="tab:blue", lw=2.5, label="driven path")
    ax.plot(poses[0, 1], poses[0, 2], "b^", ms=10, label="start")
    for p in plans[:: max(1, len(plans) // 8)]:
        if p["type"] == "path":
            q = to_odom(tuple(p["pose"]), p["path"])
            ax.plot(q[:, 0], q[:, 1], "-", color="tab:cyan", alpha=0.6, lw=1)
    xs = [s["x"] for s in truth["scene"]["sources"]] + poses[:, 1].tolist()
    ys = [s["y"] for s in truth["scene"]["sources"]] + poses[:, 2].tolist()
    pad = 1.0
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal")
    ax.set_title("world (odom frame): sources, driven and published paths", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3)
    ax.grid(alpha=0.3)
    belief = Path(path).parent / "replay" / "last_bev.npy"
    if belief.exists():
        bev = np.load(belief)
        e = bev.shape[-1] * 0.25 / 2
        axes[1].imshow(bev[1], origin="lower", extent=(-e, e, -e, e), cmap="magma", vmin=-1, vmax=0)
        last = ([p for p in plans if p["type"] == "path"] or [plans[-1]])[-1]
        q = np.asarray(last["path"], dtype=np.float64).reshape(-1, 2)
        axes[1].plot(q[:, 0], q[:, 1], "w-", lw=2, label="last path")
        for s in truth["scene"]["sources"]:
            b = _bearing_to(last["pose"], s["x"], s["y"])
            r = math.hypot(s["x"] - last["pose"][0], s["y"] - last["pose"][1])
            axes[1].plot(r * math.cos(b), r * math.sin(b), "*", ms=14, color=colors.get(s["role"], "k"), mec="w")
        axes[1].plot(0, 0, "c^", ms=9)
        axes[1].set_xlim(-e, e)
        axes[1].set_ylim(-e, e)
        axes[1].set_title("attract belief at the last plan (robot frame)")
        axes[1].legend(fontsize=7)
    ax3 = axes[2]
    if rows:
        t, e = zip(*rows)
        ax3.plot(t, e, "o-", ms=3, color="tab:purple", label="heading error to caller (deg)")
        ax3.set_ylabel("bearing error (deg)")
        ax3.set_ylim(0, 180)
    ax4 = ax3.twinx()
    ax4.plot(poses[:, 0], dist, "-", color="tab:green", label="distance to caller (m)")
    ax4.set_ylabel("distance to caller (m)")
    ax3.set_xlabel("time (s)")
    ax3.set_title("bearing error of each published path; distance")
    ax3.grid(alpha=0.3)
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
    return out


def _model_name(path: str | None) -> str:
    """A shipped model as its name (``recognizer/embedded``), any other folder as its path."""
    if path is None:
        return "unknown"
    from acousticdiffusion.resources import models_dir

    p, root = Path(path).resolve(), models_dir().resolve()
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(p)


def markdown(m: dict[str, Any], png: str) -> str:
    lat = m["latency"]["stages"]
    rows = "\n".join(f"| {k} | {v['count']} | {v['mean_ms']:.2f} | {v['p95_ms']:.2f} |" for k, v in lat.items())
    rec = m["latency"]["recognizer"].get("recognizer")
    rec_row = f"| recognizer (worker thread, per batch) | {rec['count']} | {rec['mean_ms']:.2f} | {rec['p95_ms']:.2f} |" if rec else ""
    fmt = lambda v, f: "n/a" if v is None else format(v, f)  # noqa: E731
    return f"""# AcousticDiffusion end-to-end demo

Runtime (`acousticdiffusion run`) and emulated ODAS with a simulated robot
(`acousticdiffusion odas-emulate --simulate {m['scene']['seed']}`) over loopback TCP/UDP.
Policy `{_model_name(m['policy'])}`, recognizer `{_model_name(m['recognizer'])}`.

![demo]({png})

| | value |
|---|---|
| simulated time | {m['duration_s']:.1f} s |
| plans / holds | {m['plans']} / {m['holds']} |
| mean heading error to the caller | {fmt(m['mean_bearing_error_deg'], '.1f')} deg |
| plans within 30 deg | {fmt(m['within_30deg'] and 100 * m['within_30deg'], '.1f')} % |
| distance to caller: start / final / min | {fmt(m['start_distance_m'], '.2f')} / {fmt(m['final_distance_m'], '.2f')} / {fmt(m['min_distance_m'], '.2f')} m |
| distance driven / hops blocked by an obstacle (8 ms each) | {m['distance_driven_m']:.2f} m / {m['blocked_hops']} |
| offline replay of the run log | {m['replay']['plans']} plans, identical: {m['replay']['identical']} |
| Foxglove recording (MCAP of the replay, with the caller's true bearing) | {Path(m['mcap']).name if m['mcap'] else 'none (no viz extra)'} |

## Latency (runtime process, ms)

| stage | count | mean | P95 |
|---|---:|---:|---:|
{rows}
{rec_row}
"""


def run(args: argparse.Namespace) -> int:
    t0 = time.monotonic()
    from acousticdiffusion.errors import ModelNotFoundError
    from acousticdiffusion.resources import check_models

    try:  # before two processes start and the emulator waits for a runtime that cannot load its models
        check_models("demo", {"--policy": args.policy, "--recognizer": args.recognizer})
    except ModelNotFoundError as exc:
        log.error("%s", exc)
        return 2
    try:
        m = run_demo(args)
    except RuntimeError as exc:
        log.error("%s", exc)
        return 1
    print(f"demo: {m['plans']} plans in {m['duration_s']:.1f} s of scene; mean heading error "
          f"{m['mean_bearing_error_deg']}; distance to caller {m['start_distance_m']} -> {m['final_distance_m']} m; "
          f"replay identical: {m['replay']['identical']}; report in {args.out}/report.md ({time.monotonic() - t0:.0f} s)")
    return 0
