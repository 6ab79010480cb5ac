"""What turns a window into a path: the diffusion policy here; the A* / RRT* baselines in ``baselines``.

A planner takes the window (``WindowInputs``: arrays, pose, preferred track, the tick's tracks with
roles) and a seeded generator, and returns a robot-frame path with the time each stage took. The
runtime core, replay and the closed-loop evaluation call planners only through this interface.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Protocol

import numpy as np
import numpy.typing as npt

from acousticdiffusion.policy.align import align_heading
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.policy.sampler import sample_paths
from acousticdiffusion.windows.builder import TrackView, WindowInputs

F32 = npt.NDArray[np.float32]


@dataclasses.dataclass(frozen=True)
class PlannerResult:
    path: F32  # (K, 2) robot frame, metres
    source: tuple[float, float] | None  # the planner's estimate of the target position (robot frame)
    aligned_rad: float  # rotation applied by heading alignment (0 when none)
    stages_ms: dict[str, float]
    action: str = "path"
    """``path``; ``stay`` (no caller: stand still) or ``rotate`` (turn in place to ``rotate_rad``, robot
    frame) with an empty path and the ``reason``."""
    rotate_rad: float = 0.0
    reason: str = ""
    candidates: int = 1
    rejected: int = 0
    """Candidates drawn / rejected for passing too close to an obstacle."""


class Planner(Protocol):
    name: str

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult: ...


def attraction_posterior(tracks: tuple[TrackView, ...]) -> npt.NDArray[np.float64]:
    """Per track: its share of the tick's total preference (NEUTRAL tracks 0; all 0 when none attracts)."""
    pref = np.array([t.preference if t.attract else 0.0 for t in tracks], dtype=np.float64)
    total = pref.sum()
    return pref / total if total > 0 else np.zeros_like(pref)


class TimedBackend:
    """Wraps a policy backend and adds up the time spent in its encoder and denoiser calls."""

    def __init__(self, backend: OnnxPolicy) -> None:
        self.backend = backend
        self.encoder_s = 0.0
        self.denoiser_s = 0.0

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = self.backend.condition(bev, doa, ego, latent)
        self.encoder_s += time.perf_counter() - t0
        return out

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = self.backend.denoise(sample, timestep, cond)
        self.denoiser_s += time.perf_counter() - t0
        return out

    def onestep(self, sample, cond):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = self.backend.onestep(sample, cond)
        self.denoiser_s += time.perf_counter() - t0
        return out


class PolicyPlanner:
    """The exported diffusion policy (onnxruntime) + 16-step DDIM + post-sampling heading alignment."""

    name = "acousticdiffusion"

    def __init__(self, policy: OnnxPolicy, align: bool = True, min_attraction: float = 0.05,
                 gate_rad: float = math.radians(30.0)) -> None:
        self.policy = policy
        self.align = align
        self.min_attraction = min_attraction
        self.gate_rad = gate_rad

    def plan(self, window: WindowInputs, rng: np.random.Generator) -> PlannerResult:
        timed = TimedBackend(self.policy)
        t0 = time.perf_counter()
        ins = policy_inputs({k: np.asarray(v)[None] for k, v in window.arrays.items()}, self.policy.cfg.occupancy)
        paths, source = sample_paths(timed, self.policy.cfg, self.policy.stats, ins["bev"], ins["doa"], ins["ego"],
                                     ins["latent"], rng, sampler=self.policy.sampler)
        t1 = time.perf_counter()
        path, angle = paths[0], 0.0
        if self.align and window.tracks:
            bearings = np.array([t.bearing for t in window.tracks])
            path, angle = align_heading(path, bearings, attraction_posterior(window.tracks), self.min_attraction, self.gate_rad)
        t2 = time.perf_counter()
        sampling = (t1 - t0) - timed.encoder_s - timed.denoiser_s
        return PlannerResult(np.asarray(path, dtype=np.float32), (float(source[0, 0]), float(source[0, 1])), angle,
                             {"encoder": timed.encoder_s * 1e3, "denoiser": timed.denoiser_s * 1e3,
                              "ddim": sampling * 1e3, "align": (t2 - t1) * 1e3})
