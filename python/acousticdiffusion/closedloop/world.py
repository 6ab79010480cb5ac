"""A closed-loop world: a scene whose ODAS output follows the robot wherever the planner drives it.

``ClosedLoopWorld.advance(n, command)`` moves the simulated robot hop by hop (8 ms) with the
commands ``command(pose) -> (v, w)`` (speed-capped unicycle; a step into an obstacle is refused and
counted), computes every source's direction from the array's new poses, and runs the same ODAS model
as the dataset (``sim.doa.OdasSim``, state carried across calls) on those hops. It returns the hops
as ODAS would send them (SSL and SST JSON, separated audio) plus odometry and, for evaluation
without audio, the cached recognitions the dataset uses (a track's clip recognized 0.5 s after its
birth). Time is the capture time base: the first hop has timeStamp 1, like a fresh ``odaslive``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from acousticdiffusion.angles import wrap
from acousticdiffusion.dataset.config import SynthConfig
from acousticdiffusion.dataset.episode import (
    RECOGNITION_DELAY_S,
    cached_recognition,
    detectability,
)
from acousticdiffusion.scenes.library import HOP, Library
from acousticdiffusion.scenes.scene import Scene
from acousticdiffusion.sim.doa import OdasSim, SimSource, SimStream
from acousticdiffusion.sim.geometry import array_directions
from acousticdiffusion.sim.odas_format import separated_hops, ssl_messages, sst_messages
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs

ROBOT_RADIUS_M = 0.2
Command = Callable[[tuple[float, float, float]], tuple[float, float]]


@dataclasses.dataclass
class WorldChunk:
    timestamps: npt.NDArray[np.int64]  # (n,) ODAS timeStamp of each hop
    poses: npt.NDArray[np.float64]  # (n, 3) robot pose at each hop (odom frame)
    ssl: list[bytes]
    sst: list[bytes]
    audio: list[bytes] | None
    stream: SimStream
    recognitions: list[RecognitionObs]  # cached recognitions that became available in this chunk

    def odometry(self, hop_s: float) -> list[OdomObs]:
        return [OdomObs(float(ts) * hop_s, float(p[0]), float(p[1]), float(p[2])) for ts, p in zip(self.timestamps, self.poses)]


class ClosedLoopWorld:
    def __init__(self, scene: Scene, library: Library, cfg: SynthConfig, with_audio: bool = False) -> None:
        self.scene = scene
        self.library = library
        self.cfg = cfg
        self.with_audio = with_audio
        self.hop_s = cfg.sim.hop_s
        self.sim = OdasSim(cfg.sim, np.random.default_rng([scene.seed, 2]), first_timestamp=1)
        self.pose: tuple[float, float, float] = tuple(map(float, scene.start))  # type: ignore[assignment]
        self.hop = 0
        self.blocked_hops = 0
        self.distance_m = 0.0
        self._born: set[int] = set()
        self._pending: list[RecognitionObs] = []

    @property
    def t(self) -> float:
        """Time of the last simulated hop (capture time base)."""
        return self.hop * self.hop_s

    def _blocked(self, x: float, y: float) -> bool:
        return any(math.hypot(x - o.x, y - o.y) < o.radius + ROBOT_RADIUS_M for o in self.scene.obstacles)

    def _move(self, v: float, w: float) -> None:
        ex = self.cfg.expert
        v = min(max(v, -ex.v_max), ex.v_max)
        w = min(max(w, -ex.w_max), ex.w_max)
        x, y, yaw = self.pose
        nx, ny = x + v * math.cos(yaw) * self.hop_s, y + v * math.sin(yaw) * self.hop_s
        if self._blocked(nx, ny) and not self._blocked(x, y):
            self.blocked_hops += 1
            nx, ny = x, y
        self.distance_m += math.hypot(nx - x, ny - y)
        self.pose = (nx, ny, wrap(yaw + w * self.hop_s))

    def advance(self, n_hops: int, command: Command) -> WorldChunk:
        if n_hops < 1:
            raise ValueError(f"n_hops must be >= 1, got {n_hops}")
        poses = np.zeros((n_hops, 3))
        for j in range(n_hops):
            if self.hop + j > 0:  # hop 0 is where the robot starts
                self._move(*command(self.pose))
            poses[j] = self.pose
        az, el = array_directions(self.scene.sources, poses, self.cfg.odas)
        gh = self.hop + np.arange(n_hops)
        sources = []
        for i, s in enumerate(self.scene.sources):
            act = self.library.activity[s.cls]
            k = (s.offset_hops + gh) % act.shape[1]
            audio = None
            if self.with_audio:
                clip = self.library.audio[s.cls][s.clip]
                idx = ((s.offset_hops + gh[:, None]) * HOP + np.arange(HOP)[None, :]) % clip.shape[0]
                audio = (clip[idx.reshape(-1)] * s.level).astype(np.float32)
            sources.append(SimSource(az[i], el[i], act[s.clip][k], s.level, detectability(self.cfg.sim, s.cls), audio))
        stream = self.sim.step(sources, n_hops)
        if self.with_audio and stream.separated is None:  # no sources: ODAS still sends every hop, silent
            stream = dataclasses.replace(stream, separated=np.zeros((n_hops, self.cfg.sim.slots, HOP), dtype=np.int16))
        ready = self._recognitions(stream)
        self.hop += n_hops
        return WorldChunk(stream.timestamp, poses, ssl_messages(stream), sst_messages(stream),
                          separated_hops(stream) if stream.separated is not None else None, stream, ready)

    def _recognitions(self, stream: SimStream) -> list[RecognitionObs]:
        for j in range(stream.timestamp.shape[0]):
            for tid in stream.sst_id[j].tolist():
                if tid and tid not in self._born:
                    self._born.add(tid)
                    t = float(stream.timestamp[j]) * self.hop_s + RECOGNITION_DELAY_S
                    self._pending.append(cached_recognition(self.scene, self.library, stream.track_source[tid], tid, t))
        t_end = float(stream.timestamp[-1]) * self.hop_s
        ready = sorted((r for r in self._pending if r.t <= t_end + 1e-9), key=lambda r: (r.t, r.track_id))
        self._pending = [r for r in self._pending if r.t > t_end + 1e-9]
        return ready


def make_scene(cfg: SynthConfig, library: Library, seed: int, caller: str | None = "female", competing: bool = False) -> Scene:
    """A seeded scene with the given recipe (the dataset's scene sampler: distractors, obstacles, levels)."""
    from acousticdiffusion.scenes.scene import Recipe, sample_scene

    if caller not in (None, "female", "male"):
        raise ValueError(f"caller must be 'female', 'male' or None, got {caller!r}")
    counts = {c: library.count(c) for c in library.audio}
    return sample_scene(cfg.scene, counts, seed, seed, Recipe(caller, competing))
