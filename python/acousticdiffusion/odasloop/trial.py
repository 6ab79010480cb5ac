"""One loop trial: a scene, a real odaslive, a system under test, a simulated robot; scored.

Every 0.1 s block: the controller takes what was published, the room is rendered at the array's
pose in the middle of the block (the current pose advanced by the current speeds), the block goes to
odaslive's raw socket (``realtime``: when a microphone would have delivered it; ``lockstep``: as soon
as odaslive answered the previous block, so nothing is ever late), and the robot drives 0.1 s on the
controller's commands. odaslive's sinks pass through the recording tee to the system under test:

* ``runtime``: ``acousticdiffusion run --config <trial>/robot.toml`` as a separate process, unchanged,
  on free ports written into that config; odometry goes to it as JSON lines over UDP at 50 Hz and
  its paths come back the same way, as on a robot.
* ``odas-goal``: the baseline, straight toward the most active SST track (``robot.OdasGoalController``).
* ``none``: scripted motion (``ScriptedMotion``), for the corpus.

When odaslive dies mid-trial it is restarted on the same profile (the audio of the gap is lost, as on
a robot) and counted; ``max_restarts`` bounds that. Every port is picked free per trial, so several
loops can run on one machine at once (the runtime binds its own free ports and reports them).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odasloop import score
from acousticdiffusion.odasloop.array import (
    ENERGY_MU,
    PROBATION,
    ArrayGeometry,
    OdasProfile,
    check_energy_mu,
    check_probation,
)
from acousticdiffusion.odasloop.odaslive import OdasDied, OdasProcess, find_odaslive
from acousticdiffusion.odasloop.render import BLOCK, SAMPLE_RATE, RoomRenderer, source_signal, to_s16le
from acousticdiffusion.odasloop.robot import OdasGoalController, PathController, ScriptedMotion, Unicycle
from acousticdiffusion.odasloop.scene import LoopScene
from acousticdiffusion.odasloop.sockets import OdasTee, RawFeed

log = logging.getLogger(__name__)

CONTROLLERS = ("runtime", "odas-goal", "none")
PACES = ("realtime", "lockstep")
BLOCK_S = BLOCK / SAMPLE_RATE
LATE_S = 0.01
"""A block sent more than this after a microphone would have delivered it makes its hops late."""


@dataclasses.dataclass(frozen=True)
class TrialSettings:
    controller: str = "runtime"
    pace: str = "realtime"
    seed: int = 0
    duration_s: float = 0.0
    """0: the scene's."""
    policy: str | None = None
    """Policy folder or shipped model the runtime loads (None: the runtime's own default)."""
    recognizer: str | None = None
    """Recognizer checkpoint folder or shipped model the runtime loads (None: the runtime's own default)."""
    motion: ScriptedMotion = ScriptedMotion()
    kill_odas_at_s: float = 0.0
    """> 0: kill odaslive once at this loop time (shows that a crash is survived and counted)."""
    max_restarts: int = 5
    connect_timeout_s: float = 30.0
    answer_timeout_s: float = 20.0
    runtime_start_timeout_s: float = 240.0
    record: bool = True
    runtime_args: tuple[str, ...] = ()
    """More arguments for the runtime's ``acousticdiffusion run`` (e.g. ``--foxglove 8765 --mcap``)."""
    geometry: ArrayGeometry = ArrayGeometry()
    extrinsic: OdasConfig = OdasConfig()
    odas_energy_mu: tuple[float, float] = ENERGY_MU
    """SST's energy model of our odaslive profile (``OdasProfile.energy_mu``: active, inactive)."""
    odas_probation: tuple[int, float] = PROBATION
    """SST's probation of a new track in our odaslive profile (``OdasProfile.probation``: hops, threshold)."""

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller = {self.controller!r}: must be one of {CONTROLLERS}")
        if self.pace not in PACES:
            raise ValueError(f"pace = {self.pace!r}: must be one of {PACES}")
        if self.duration_s < 0 or self.kill_odas_at_s < 0 or self.max_restarts < 0:
            raise ValueError("duration_s, kill_odas_at_s and max_restarts must be >= 0")
        check_energy_mu(self.odas_energy_mu, "odas_energy_mu")  # before a trial starts anything
        object.__setattr__(self, "odas_probation", check_probation(self.odas_probation, "odas_probation"))


def runtime_policy(policy: str | None) -> str:
    """The policy a trial's runtime loads: ``policy``, or the shipped robot.toml's ``[runtime] policy``."""
    if policy is not None:
        return policy
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.tomlconfig import read_toml

    return str(read_toml(shipped_config("robot"))["runtime"]["policy"])


def runtime_config_text(ssl: int, sst: int, sep: int, odom: int, path: int, policy: str | None, seed: int,
                        recognizer: str | None = None) -> str:
    """The trial's runtime config: the defaults (the shipped robot.toml) with this trial's ports (0: the
    runtime picks a free one), seed, policy and recognizer (None: the runtime's default)."""
    chosen = "" if policy is None else f"policy = {json.dumps(policy)}\n"
    chosen += "" if recognizer is None else f"recognizer = {json.dumps(recognizer)}\n"
    return (f'[runtime]\n{chosen}log_dir = ""\nseed = {seed}\nstatus_every_s = 5.0\n\n'
            f'[odometry]\ntransport = "udp"\nport = {odom}\n\n[publish]\ntransport = "udp"\nport = {path}\n\n'
            f'[odas_listener]\nssl_port = {ssl}\nsst_port = {sst}\nseparated_port = {sep}\npostfiltered_port = -1\n')


def listening_ports(log_text: str) -> dict[str, Any] | None:
    """The ports in the runtime's ``listening: {...}`` log line, None before it is written."""
    import ast

    for line in log_text.splitlines():
        if "listening: {" in line:
            return ast.literal_eval(line[line.index("listening: ") + len("listening: "):])  # type: ignore[no-any-return]
    return None


def _runtime_recognizer(out: Path, settings: TrialSettings) -> str | None:
    """The recognizer checkpoint the trial's runtime loaded (its run log's meta.json), else the one asked for."""
    meta = out / "run" / "meta.json"
    if meta.is_file():
        return json.loads(meta.read_text()).get("recognizer") or settings.recognizer
    return settings.recognizer


class RuntimeProcess:
    """``acousticdiffusion run`` as a separate process; it binds free ports itself (0 in its config)
    and the ports it got are read from its ``listening:`` log line, so concurrent loops never race for
    a port. Odometry is sent to it at 50 Hz."""

    def __init__(self, out: Path, policy: str | None, seed: int, path_port: int, pose: Any, timeout: float,
                 extra_args: tuple[str, ...] = (), recognizer: str | None = None) -> None:
        cfg = atomic.write_text(out / "robot.toml", runtime_config_text(0, 0, 0, 0, path_port, policy, seed, recognizer))
        self.log = out / "runtime.log"
        self._fh = self.log.open("wb")
        self.proc = subprocess.Popen([sys.executable, "-m", "acousticdiffusion.cli", "run", "--config", str(cfg),
                                      "--run-dir", str(out / "run"), *extra_args], stdout=self._fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout
        while (ports := listening_ports(self.log.read_text(errors="replace"))) is None:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the runtime exited with {self.proc.returncode} at start; see {self.log}:\n"
                                   + self.log.read_text(errors="replace")[-1500:])
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the runtime did not start listening within {timeout:.0f} s; see {self.log}")
            time.sleep(0.2)
        self.ports = {s: int(ports[s]) for s in ("ssl", "sst", "separated")}
        self.odom_port = int(ports["odometry"])
        self._pose = pose
        self._stop = threading.Event()
        self._odom = threading.Thread(target=self._send_odometry, name="odometry", daemon=True)
        self._odom.start()

    def _send_odometry(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            while not self._stop.wait(0.02):
                x, y, yaw = self._pose()
                s.sendto(json.dumps({"x": x, "y": y, "yaw": yaw}).encode() + b"\n", ("127.0.0.1", self.odom_port))

    def stop(self) -> int | None:
        self._stop.set()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._fh.close()
        return self.proc.returncode


@dataclasses.dataclass
class Pacing:
    lateness_s: list[float] = dataclasses.field(default_factory=list)
    hops: list[int] = dataclasses.field(default_factory=list)

    def summary(self, pace: str) -> dict[str, Any]:
        late = np.asarray(self.lateness_s)
        hops = np.asarray(self.hops)
        is_late = late > LATE_S
        return {"pace": pace, "blocks": int(late.size), "late_blocks": int(is_late.sum()),
                "late_hops": int(hops[is_late].sum()) if late.size else 0, "hops": int(hops.sum()) if hops.size else 0,
                "max_late_ms": float(late.max() * 1e3) if late.size else 0.0,
                "p99_late_ms": float(np.percentile(late, 99) * 1e3) if late.size else 0.0,
                "late_threshold_ms": LATE_S * 1e3}


class _Odas:
    """The odaslive side of a trial: the binary, its profile, the raw feed, restarts."""

    def __init__(self, binary: Path, profile: Path, log_path: Path, feed: RawFeed, tee: OdasTee,
                 settings: TrialSettings) -> None:
        self.binary, self.profile, self.log_path = binary, profile, log_path
        self.feed, self.tee, self.settings = feed, tee, settings
        self.restarts = 0
        self.exit_codes: list[int | None] = []
        self.hops_before = 0
        self.proc = self._start(0)

    def _start(self, hop_offset: int) -> OdasProcess:
        self.tee.new_generation(hop_offset)
        proc = OdasProcess(self.binary, self.profile, self.log_path)
        try:
            self.feed.accept(proc, self.settings.connect_timeout_s)
        except OdasDied:
            proc.stop()
            raise
        return proc

    @property
    def hops_total(self) -> int:
        return self.hops_before + self.feed.hops_sent

    def restart(self, why: str) -> None:
        self.restarts += 1
        log.warning("odaslive died (%s); restart %d", why, self.restarts)
        if self.restarts > self.settings.max_restarts:
            raise self.proc.died(f"{self.restarts} times in this trial (max_restarts = {self.settings.max_restarts})")
        self.hops_before = self.hops_total
        self.feed.drop()
        self.exit_codes.append(self.proc.stop())
        self.proc = self._start(self.hops_before)

    def send(self, data: bytes) -> int:
        if not self.proc.alive():
            self.restart(f"exit status {self.proc.returncode()}")
        try:
            return self.feed.send(data)
        except OdasDied as exc:
            self.restart(str(exc))
            return 0

    def finish(self) -> None:
        self.feed.end()
        if self.proc.wait(15.0) is None:
            log.warning("odaslive did not exit 15 s after the end of its input; stopping it")
        self.exit_codes.append(self.proc.stop())


def run_trial(scene: LoopScene, settings: TrialSettings, out: Path, binary: Path | None = None,
              on_block: Any = None) -> dict[str, Any]:
    """Run one trial into folder ``out``; returns (and writes ``trial.json``) its result."""
    binary = binary or find_odaslive()
    out.mkdir(parents=True, exist_ok=True)
    duration = settings.duration_s or scene.duration_s
    if duration != scene.duration_s:
        scene = dataclasses.replace(scene, duration_s=duration)
    rng = np.random.default_rng([settings.seed, 0])
    signals, clips = zip(*[source_signal(scene, s, rng) for s in scene.sources])
    geo, ext = settings.geometry, settings.extrinsic
    h = scene.robot.base_height_m
    robot = Unicycle(scene.robot.start, scene.room.size_m[:2], [s.position_m[:2] for s in scene.sources])
    renderer = RoomRenderer(scene, list(signals), geo.in_room(scene.robot.start, h, ext), settings.seed)
    feed = RawFeed()
    runtime: RuntimeProcess | None = None
    controller: Any
    if settings.controller == "runtime":
        controller = PathController()
        runtime = RuntimeProcess(out, settings.policy, settings.seed, controller.port, lambda: robot.pose,
                                 settings.runtime_start_timeout_s, settings.runtime_args, settings.recognizer)
        forward: dict[str, int | None] = dict(runtime.ports)
    else:
        forward = {"ssl": None, "sst": None, "separated": None}
    tee = OdasTee(forward, ext, record=settings.record)
    if settings.controller == "odas-goal":
        controller = OdasGoalController(tee.latest_sst)
    elif settings.controller == "none":
        controller = settings.motion
    profile = atomic.write_text(out / "odas.cfg", OdasProfile(feed.port, tee.ports["ssl"], tee.ports["sst"],
                                                              tee.ports["separated"], geometry=geo,
                                                              energy_mu=settings.odas_energy_mu,
                                                              probation=settings.odas_probation).text())
    pacing = Pacing()
    poses = [(0.0, *robot.pose)]
    clipped = 0
    load_before = os.getloadavg()
    cpu0 = time.process_time()
    odas: _Odas | None = None
    killed = False
    try:
        odas = _Odas(binary, profile, out / "odaslive.log", feed, tee, settings)
        t0 = time.monotonic()
        for b in range(renderer.blocks):
            t = b * BLOCK_S
            controller.poll(t, robot.pose)
            y = renderer.block(b, geo.in_room(robot.predict(BLOCK_S / 2), h, ext))
            data, c = to_s16le(y)
            clipped += c
            if settings.pace == "realtime":
                wait = t0 + (b + 1) * BLOCK_S - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                pacing.lateness_s.append(max(0.0, -wait))
            else:
                pacing.lateness_s.append(0.0)
            pacing.hops.append(odas.send(data))
            if settings.pace == "lockstep":
                try:
                    tee.wait_answered(odas.feed.hops_sent, settings.answer_timeout_s, odas.proc)
                except OdasDied as exc:
                    odas.restart(str(exc))
            if settings.kill_odas_at_s > 0 and not killed and t >= settings.kill_odas_at_s:
                odas.proc.proc.kill()
                killed = True
            robot.advance(controller.command, BLOCK_S)
            poses.append((t + BLOCK_S, *robot.pose))
            if on_block is not None:
                on_block(b, renderer.blocks)
        odas.finish()
        if runtime is not None:
            time.sleep(1.0)
            controller.poll(duration, robot.pose)
    finally:
        if odas is not None and odas.proc.alive():
            odas.proc.stop()
        runtime_rc = runtime.stop() if runtime is not None else None
        tee.close()
        feed.close()
        if hasattr(controller, "close"):
            controller.close()
    wall = time.monotonic() - t0
    result = _result(scene, settings, list(clips), np.asarray(poses), tee, odas, renderer, robot, controller, pacing,
                     clipped, duration, wall, time.process_time() - cpu0, load_before, runtime_rc)
    result["recognizer"] = _runtime_recognizer(out, settings) if settings.controller == "runtime" else None
    if settings.record:
        write_captures(out, scene, tee, result)
    atomic.write_json(out / "trial.json", result)
    return result


def _track_points(sst: dict[str, np.ndarray], min_activity: float, every: int = 5) -> list[list[float]]:
    """[t, azimuth (array frame, deg), id] of every live track in every ``every``-th SST message."""
    pts = []
    for i in range(0, sst["t"].size, every):
        for k in np.nonzero((sst["id"][i] != 0) & (sst["activity"][i] >= min_activity))[0]:
            pts.append([round(float(sst["t"][i]), 3), round(math.degrees(float(sst["azimuth"][i, k])), 1), int(sst["id"][i, k])])
    return pts


def write_captures(out: Path, scene: LoopScene, tee: OdasTee, result: dict[str, Any]) -> list[Path]:
    """Each odaslive run as a capture folder ``odas-run<i>`` (``ssl.json``, ``sst.json``,
    ``separated.raw`` as odaslive sent them, and ``truth.json`` with the sources in the room frame and
    the robot's odometry on that run's time base), which ``acousticdiffusion replay`` reads."""
    folders = []
    hop_s = 128 / SAMPLE_RATE
    for g in tee.generations:
        d = out / f"odas-run{g.index}"
        t0 = g.hop_offset * hop_s
        odo = [[round(p[0] - t0, 4), p[1], p[2], p[3]] for p in result["poses"] if p[0] >= t0 - 1e-9]
        atomic.write_bytes(d / "ssl.json", bytes(g.raw["ssl"]))
        atomic.write_bytes(d / "sst.json", bytes(g.raw["sst"]))
        atomic.write_bytes(d / "separated.raw", bytes(g.raw["separated"]))
        atomic.write_json(d / "truth.json", {
            "format": "acousticdiffusion-odasloop-capture/1", "scene": scene.name, "seed": result["seed"],
            "loop_time_offset_s": t0, "room": result["room"], "base_height_m": scene.robot.base_height_m,
            "sources": [{"name": s["name"], "role": s["role"], "cls": s["cls"], "x": s["position_m"][0],
                         "y": s["position_m"][1], "z": s["position_m"][2], "level_db": s["level_db"],
                         "start_s": s["start_s"], "stop_s": s["stop_s"], "clip": s["clip"]} for s in result["sources"]],
            "odometry": odo, "tracks": result["tracks"] if g.index == 0 else None})
        folders.append(d)
    return folders


def _result(scene: LoopScene, settings: TrialSettings, clips: list[int], poses: np.ndarray, tee: OdasTee, odas: _Odas,
            renderer: RoomRenderer, robot: Unicycle, controller: Any, pacing: Pacing, clipped: int, duration: float,
            wall: float, cpu: float, load_before: tuple[float, float, float], runtime_rc: int | None) -> dict[str, Any]:
    ext = settings.extrinsic
    hop_s = ext.hop_size / ext.sample_rate
    sst_msgs = [m for g in tee.generations for m in g.sst]
    offsets = [g.hop_offset for g in tee.generations for _ in g.sst]
    sst = score.sst_arrays(sst_msgs, hop_s, offsets)
    xyz = np.array([s.position_m for s in scene.sources], dtype=np.float64)
    truth_az = score.true_azimuths(poses, sst["t"], xyz, scene.robot.base_height_m, ext)
    names = [s.name for s in scene.sources]
    caller = next((i for i, s in enumerate(scene.sources) if s.role == "caller"), None)
    caller_from = scene.sources[caller].start_s if caller is not None else 0.0
    acc = score.odas_accuracy(sst, truth_az, caller, caller_from, ext.min_activity)
    appr = score.approach(poses, tuple(xyz[caller, :2])) if caller is not None else None
    received = getattr(controller, "received", [])
    res: dict[str, Any] = {
        "format": "acousticdiffusion-odasloop-trial/1", "scene": scene.name, "scene_file": scene.origin,
        "description": scene.description, "seed": settings.seed, "controller": settings.controller,
        "pace": settings.pace, "duration_s": duration, "policy": runtime_policy(settings.policy) if settings.controller == "runtime" else None,
        "room": dataclasses.asdict(scene.room), "robot_start": list(scene.robot.start),
        "base_height_m": scene.robot.base_height_m, "array_yaw_deg": math.degrees(ext.array_yaw),
        "odas_profile": {"array_side_m": settings.geometry.side_m, "energy_mu": list(settings.odas_energy_mu),
                         "probation": list(settings.odas_probation)},
        "sources": [{**dataclasses.asdict(s), "clip": c} for s, c in zip(scene.sources, clips)],
        "approach": None if appr is None else {k: v for k, v in appr.items() if not isinstance(v, np.ndarray)},
        "odas": acc, "tracks": score.associate(sst, truth_az, names, ext.min_activity),
        "odas_restarts": odas.restarts if odas else 0, "odas_exit_codes": odas.exit_codes if odas else [],
        "odas_generations": [{"hop_offset": g.hop_offset, "sst_messages": len(g.sst), "ssl_messages": g.ssl_count,
                              "separated_hops": g.latest["separated"], "parse_errors": g.parse_errors} for g in tee.generations],
        "forward_failures": tee.forward_failures, "runtime_exit": runtime_rc,
        "plans": sum(1 for m in received if m["type"] == "path"), "holds": sum(1 for m in received if m["type"] == "hold"),
        "pacing": pacing.summary(settings.pace),
        "render_cpu_s_per_audio_s": renderer.cpu_s / duration, "loop_cpu_s_per_audio_s": cpu / duration,
        "wall_s": wall, "clipped_samples": clipped, "blocked_steps": robot.blocked_steps, "distance_driven_m": robot.distance_m,
        "load_average": {"before": list(load_before), "after": list(os.getloadavg())}, "cpus": os.cpu_count(),
        "poses": poses.round(4).tolist(),
        "heading_error_deg": None if appr is None else appr["heading_error_deg"].round(2).tolist(),
        "published": [{k: m[k] for k in ("t", "type", "anchor", "path")} for m in received[:: max(1, len(received) // 40)]],
        "odas_track_points": _track_points(sst, ext.min_activity),
        "truth_azimuth_deg": {"t": sst["t"][::5].round(3).tolist(),
                              **{n: np.degrees(truth_az[::5, j]).round(1).tolist() for j, n in enumerate(names)}},
    }
    return res
