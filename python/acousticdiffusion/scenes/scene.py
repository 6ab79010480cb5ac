"""Scene description and the seeded scene sampler (TOML table ``[scene]``).

A scene is a world in the odom frame: a HELP-designated caller (female or male voice) or none,
optionally a competing calm speaker, 0-4 non-speech distractors of the paper's classes, circular
obstacles, the robot's start pose and how it moves before the window (DESIGN.md section 8).
A no-caller scene contains no speech at all: the expert then stays put.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from acousticdiffusion.angles import wrap
from acousticdiffusion.scenes.library import DISTRACTOR_CLASSES
from acousticdiffusion.tomlconfig import load

MOTIONS = ("expert", "turn", "wander", "still")


@dataclasses.dataclass(frozen=True)
class SceneSource:
    role: str  # "caller" | "competing" | "distractor"
    cls: str  # library class
    clip: int
    offset_hops: int  # where in the (looping) clip the scene starts
    x: float
    y: float
    height: float  # metres above the floor
    level: float  # energy factor of its SSL potentials


@dataclasses.dataclass(frozen=True)
class Obstacle:
    x: float
    y: float
    radius: float


@dataclasses.dataclass(frozen=True)
class Recipe:
    """What a window must contain (the val split fixes these; train samples them)."""

    caller: str | None  # "female" | "male" | None
    competing: bool


@dataclasses.dataclass(frozen=True)
class Scene:
    index: int
    seed: int
    sources: tuple[SceneSource, ...]
    obstacles: tuple[Obstacle, ...]
    start: tuple[float, float, float]
    duration_s: float
    motion: str
    first_timestamp: int
    caller_silent_s: float = 0.0
    """The caller stops calling this long before the window tick (0: calls to the end)."""

    def by_role(self, role: str) -> list[SceneSource]:
        return [s for s in self.sources if s.role == role]


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """TOML table ``[scene]``."""

    p_caller: float = 0.75
    p_female: float = 0.54
    p_competing: float = 0.38
    distractor_count_probs: tuple[float, ...] = (0.15, 0.35, 0.3, 0.15, 0.05)
    """P(0, 1, 2, ... distractors); at most layout.MAX_DISTRACTORS."""
    range_min_m: float = 1.5
    range_max_m: float = 7.0
    min_separation_deg: float = 25.0
    """Bearing separation (from the start pose) between the caller and a competing speaker."""
    height_min_m: float = 0.2
    height_max_m: float = 1.7
    obstacles_max: int = 4
    obstacle_radius_min_m: float = 0.2
    obstacle_radius_max_m: float = 0.5
    obstacle_clearance_m: float = 0.7
    observe_min_s: float = 4.0
    observe_max_s: float = 7.0
    """The robot observes (and moves) this long before the window tick."""
    motion_probs: tuple[float, float, float, float] = (0.45, 0.2, 0.25, 0.1)
    """P(expert, turn in place, wander, still) for the motion before the window."""
    level_db_sigma: float = 2.0
    first_timestamp_max: int = 200000
    p_caller_silent_end: float = 0.2
    """P(a train scene's caller stops calling before the window tick): the expert still goes to
    where they were, so the policy learns to keep going after the voice (and its ODAS track) ends.
    The val split always uses 0 (the paper's composition: callers calling)."""
    silent_end_min_s: float = 1.0
    silent_end_max_s: float = 4.0

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "scene") -> SceneConfig:
        return load(cls, path, section)

    def __post_init__(self) -> None:
        if not 0.0 < self.silent_end_min_s <= self.silent_end_max_s:
            raise ValueError(f"SceneConfig.silent_end_min_s/max_s = {self.silent_end_min_s}/{self.silent_end_max_s}")
        for name in ("p_caller", "p_female", "p_competing", "p_caller_silent_end"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"SceneConfig.{name} = {v!r}: must be in [0, 1]")
        for name in ("distractor_count_probs", "motion_probs"):
            v = getattr(self, name)
            if any(q < 0 for q in v) or not math.isclose(sum(v), 1.0, abs_tol=1e-6):
                raise ValueError(f"SceneConfig.{name} = {v!r}: must be >= 0 and sum to 1")
        if not 0 < self.range_min_m < self.range_max_m:
            raise ValueError(f"SceneConfig.range_min_m/range_max_m = {self.range_min_m}/{self.range_max_m}")
        if self.observe_min_s < 1.5 or self.observe_max_s < self.observe_min_s:
            raise ValueError(f"SceneConfig.observe_min_s/max_s = {self.observe_min_s}/{self.observe_max_s}: need 1.5 <= min <= max")


def draw_recipe(cfg: SceneConfig, rng: np.random.Generator) -> Recipe:
    if rng.random() >= cfg.p_caller:
        return Recipe(None, False)
    return Recipe("female" if rng.random() < cfg.p_female else "male", bool(rng.random() < cfg.p_competing))


def _place(rng: np.random.Generator, cfg: SceneConfig, start: tuple[float, float, float], avoid: list[float]) -> tuple[float, float, float]:
    """Position at a random bearing (kept ``min_separation`` from ``avoid`` bearings) and range; returns x, y, bearing."""
    for _ in range(100):
        b = float(rng.uniform(-math.pi, math.pi))
        if all(abs(wrap(b - a)) >= math.radians(cfg.min_separation_deg) for a in avoid):
            break
    r = float(rng.uniform(cfg.range_min_m, cfg.range_max_m))
    x0, y0, yaw = start
    return x0 + r * math.cos(yaw + b), y0 + r * math.sin(yaw + b), b


def sample_scene(cfg: SceneConfig, counts: dict[str, int], seed: int, index: int, recipe: Recipe | None = None) -> Scene:
    """One scene from ``seed`` (deterministic); ``counts`` = library clips per class."""
    rng = np.random.default_rng(seed)
    recipe = recipe or draw_recipe(cfg, rng)
    start = (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), float(rng.uniform(-math.pi, math.pi)))
    duration = float(rng.uniform(cfg.observe_min_s, cfg.observe_max_s))
    hops_clip = 1280

    def source(role: str, cls: str, avoid: list[float]) -> tuple[SceneSource, float]:
        x, y, b = _place(rng, cfg, start, avoid)
        return SceneSource(role, cls, int(rng.integers(0, counts[cls])), int(rng.integers(0, hops_clip)), x, y,
                           float(rng.uniform(cfg.height_min_m, cfg.height_max_m)),
                           float(10 ** (rng.normal(0.0, cfg.level_db_sigma) / 20.0))), b

    sources: list[SceneSource] = []
    bearings: list[float] = []
    if recipe.caller is not None:
        s, b = source("caller", f"caller_{recipe.caller}", [])
        sources.append(s)
        bearings.append(b)
        if recipe.competing:
            s, b = source("competing", "speech_female" if rng.random() < 0.5 else "speech_male", bearings)
            sources.append(s)
            bearings.append(b)
    n_dis = int(rng.choice(len(cfg.distractor_count_probs), p=np.asarray(cfg.distractor_count_probs)))
    for _ in range(n_dis):
        s, _b = source("distractor", str(rng.choice(DISTRACTOR_CLASSES)), [])
        sources.append(s)
    obstacles: list[Obstacle] = []
    for _ in range(int(rng.integers(0, cfg.obstacles_max + 1))):
        for _try in range(20):
            if sources and rng.random() < 0.5:  # often between the robot and a source
                tgt = sources[0]
                f = float(rng.uniform(0.3, 0.7))
                ox = start[0] + f * (tgt.x - start[0]) + float(rng.normal(0, 0.5))
                oy = start[1] + f * (tgt.y - start[1]) + float(rng.normal(0, 0.5))
            else:
                r = float(rng.uniform(1.0, cfg.range_max_m))
                a = float(rng.uniform(-math.pi, math.pi))
                ox, oy = start[0] + r * math.cos(a), start[1] + r * math.sin(a)
            rad = float(rng.uniform(cfg.obstacle_radius_min_m, cfg.obstacle_radius_max_m))
            pts = [(start[0], start[1])] + [(s.x, s.y) for s in sources]
            if all(math.hypot(ox - px, oy - py) > rad + cfg.obstacle_clearance_m for px, py in pts):
                obstacles.append(Obstacle(ox, oy, rad))
                break
    motion = MOTIONS[int(rng.choice(len(MOTIONS), p=np.asarray(cfg.motion_probs)))]
    first_ts = 1 + int(rng.integers(0, cfg.first_timestamp_max))
    silent = 0.0
    quiet = np.random.default_rng([seed, 9])  # its own stream: every other draw stays as it was
    if recipe.caller is not None and quiet.random() < cfg.p_caller_silent_end:
        silent = min(float(quiet.uniform(cfg.silent_end_min_s, cfg.silent_end_max_s)), duration - 2.5)
        silent = silent if silent >= cfg.silent_end_min_s else 0.0  # at least 2.5 s of calling first
    return Scene(index, seed, tuple(sources), tuple(obstacles), start, duration, motion, first_ts, silent)
