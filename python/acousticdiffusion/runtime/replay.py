"""Offline runs of the runtime core: over an ODAS capture folder, or over a recorded run log.

``capture_inputs`` turns a capture (``ssl.json``, ``sst.json``, ``separated.raw``) into the core's input
sequence in stream order: per hop the odometry up to that hop (a log, or the robot standing still at
the origin), the SSL and SST messages, and the recognitions the recognizer makes from that hop's
audio (inline: offline there is no tick to protect). ``run_inputs`` feeds any input sequence to a core
and collects the plans. ``caller_truth`` reads a capture's ground truth as the caller's robot-frame
bearing over time (real captures: the array-frame azimuth turned by the array extrinsic; simulated
ones: the caller's position seen from the logged odometry).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from acousticdiffusion.angles import wrap
from acousticdiffusion.odas.captures import read_capture
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.runtime.core import Input, Plan, RuntimeCore
from acousticdiffusion.runtime.recognition import RecognitionStage
from acousticdiffusion.windows.assembler import OdomHistory
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs

BearingFn = Callable[[float], float | None]


def read_odometry(path: str | Path) -> list[OdomObs]:
    """JSON lines ``{"t": s, "x": m, "y": m, "yaw": rad}`` on the capture's time base, in time order."""
    out = []
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            out.append(OdomObs(float(d["t"]), float(d["x"]), float(d["y"]), float(d["yaw"])))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}:{n}: an odometry line needs numbers t, x, y, yaw ({exc}): {line[:80]!r}") from None
    return out


def capture_odometry(folder: str | Path) -> list[OdomObs] | None:
    """The odometry of a simulated capture (``truth.json`` ``odometry``), None for a real one."""
    p = Path(folder) / "truth.json"
    if not p.is_file():
        return None
    odo = json.loads(p.read_text()).get("odometry")
    return [OdomObs(*map(float, row)) for row in odo] if odo else None


def capture_inputs(folder: str | Path, odas: OdasConfig, stage: RecognitionStage | None,
                   odometry: Sequence[OdomObs] | None = None) -> Iterator[Input]:
    cap = read_capture(folder, odas)
    if cap.ssl is None or cap.sst is None:
        raise ValueError(f"{folder}: replay needs ssl.json and sst.json")
    ssl, sst, audio = cap.ssl, cap.sst, cap.audio
    hop_of_ts = {} if audio is None else {int(ts): h for h, ts in enumerate(audio.timestamp.tolist())}
    odo = list(odometry) if odometry is not None else None
    j = 0
    n = max(len(ssl), len(sst))
    for i in range(n):
        t = float(sst.t[i]) if i < len(sst) else float(ssl.t[i])
        if odo is None:
            yield OdomObs(t, 0.0, 0.0, 0.0)
        else:
            while j < len(odo) and odo[j].t <= t + 1e-9:
                yield odo[j]
                j += 1
        if i < len(ssl):
            yield ssl.obs(i)
        if i < len(sst):
            yield sst.obs(i)
            h = hop_of_ts.get(int(sst.timestamp[i]))
            if stage is not None and audio is not None and h is not None:
                yield from stage.recognize(stage.feed(audio.track_ids[h], audio.samples[h]), t)


def run_inputs(core: RuntimeCore, inputs: Iterable[Input], on_input: Callable[[Input], None] | None = None) -> list[Plan]:
    plans: list[Plan] = []
    for obs in inputs:
        if on_input is not None:
            on_input(obs)
        plans.extend(core.push(obs))
    return plans


def caller_truth(folder: str | Path, odas: OdasConfig, odometry: Sequence[OdomObs] | None = None) -> BearingFn | None:
    """t -> the caller's bearing in the robot frame (radians), from the capture's ``truth.json``."""
    p = Path(folder) / "truth.json"
    if not p.is_file():
        return None
    truth = json.loads(p.read_text())
    callers = [s for s in truth.get("sources", []) if s.get("role") == "caller" or s.get("name") == "caller"]
    if not callers:
        return None
    c = callers[0]
    if "x" in c:  # simulated: a position in the odom frame
        hist = OdomHistory(odometry or capture_odometry(folder) or [])

        def sim_bearing(t: float) -> float | None:
            pose = hist.at(t)
            if pose is None:
                return None
            x, y, yaw = pose
            return wrap(math.atan2(c["y"] - y, c["x"] - x) - yaw)

        return sim_bearing
    if c.get("trajectory"):
        tr = c["trajectory"]
        ts, az = np.asarray(tr["t_s"], float), np.radians(np.asarray(tr["azimuth_deg"], float))
    else:
        ts, az = np.array([0.0]), np.radians(np.array([float(c["azimuth_deg"])]))
    yaw = odas.array_yaw

    def real_bearing(t: float) -> float | None:
        a = float(np.interp(t, ts, np.unwrap(az))) if ts.size > 1 else float(az[0])
        return wrap(a + yaw)

    return real_bearing


def tick_errors(plans: Sequence[Plan], truth: BearingFn, after_s: float = 3.0) -> np.ndarray:
    """At every 10 Hz tick from ``after_s`` (ODAS time) to the last plan: |heading - caller bearing|
    in degrees of the path published last (holds excluded); a path that barely moves counts as
    180 deg (it points nowhere). The score of the capture replays (docs/runtime.md)."""
    live = [p for p in plans if not p.hold and p.t is not None]
    if not live:
        return np.zeros(0)
    times = np.array([p.t for p in live])
    out = []
    for k in range(int(round(after_s * 10)), int(live[-1].t * 10 + 1e-9) + 1):
        t = k / 10
        i = int(np.searchsorted(times, t + 1e-9)) - 1
        b = truth(t)
        if i < 0 or b is None:
            continue
        h = live[i].heading
        out.append(180.0 if h is None else abs(math.degrees(wrap(h - b))))
    return np.asarray(out)
