"""Loop scenes: a shoebox room, the robot's start, and the sources playing in it (one TOML file each).

```toml
description = "one distressed caller, nothing else"
duration_s = 40.0
seeds = [0, 1]              # the seeds Table VI runs
library_split = "val"       # which source-audio library clips play (val: never seen in fitting)

[room]
size_m = [9.0, 7.0, 3.0]    # x, y, z extent; the odom frame is the room's corner frame
rt60_s = 0.4                # reverberation time (Sabine absorption from it)
max_order = 8               # image-source order; a diffuse tail of the same RT60 follows
noise_dbfs = -50.0          # uncorrelated sensor noise per microphone (RMS)

[robot]
start = [2.0, 3.5, 0.0]     # base_link x, y (m), yaw (rad)
base_height_m = 0.2         # base_link above the floor (the array is the extrinsic's 0.30 m higher)

[[sources]]
name = "caller"
role = "caller"             # caller | competing | distractor
cls = "caller_female"       # a source-audio library class (acousticdiffusion.scenes.library.CLASSES)
position_m = [7.0, 5.0, 1.2]
level_db = -20.0            # dBFS of the direct sound 1 m away while the source sounds
start_s = 1.0               # silent before
stop_s = 0.0                # silent after (0: plays to the end)
clip = -1                   # library clip index; -1: the trial seed picks one
audio = ""                  # a 16 kHz mono WAV/FLAC to play instead (relative to this file)
```

Every error names the file and the key (``[[sources]] 2 `cls```); nothing is silently defaulted.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from acousticdiffusion.scenes.library import CALLER_CLASSES, CLASSES, SPEAKER_CLASSES
from acousticdiffusion.tomlconfig import ConfigError, from_mapping, read_toml

ROLES = ("caller", "competing", "distractor")
SPLITS = ("train", "val")
SAMPLE_RATE = 16000


@dataclasses.dataclass(frozen=True)
class RoomSpec:
    size_m: tuple[float, float, float] = (9.0, 7.0, 3.0)
    rt60_s: float = 0.4
    max_order: int = 8
    noise_dbfs: float = -50.0


@dataclasses.dataclass(frozen=True)
class RobotStart:
    start: tuple[float, float, float] = (2.0, 3.5, 0.0)
    base_height_m: float = 0.2


@dataclasses.dataclass(frozen=True)
class SourceSpec:
    name: str
    role: str
    cls: str
    position_m: tuple[float, float, float]
    level_db: float = -20.0
    start_s: float = 0.0
    stop_s: float = 0.0
    clip: int = -1
    audio: str = ""


@dataclasses.dataclass(frozen=True)
class LoopScene:
    name: str
    room: RoomSpec
    robot: RobotStart
    sources: tuple[SourceSpec, ...]
    duration_s: float = 40.0
    seeds: tuple[int, ...] = (0, 1)
    library_split: str = "val"
    description: str = ""
    origin: str = ""
    """The file the scene came from ("" when built in code); audio paths are relative to it."""

    def by_role(self, role: str) -> list[SourceSpec]:
        return [s for s in self.sources if s.role == role]

    @property
    def caller(self) -> SourceSpec | None:
        c = self.by_role("caller")
        return c[0] if c else None


def _fail(where: str, key: str, value: Any, why: str) -> ConfigError:
    return ConfigError(f"{where}: `{key}` = {value!r}: {why}")


def validate(scene: LoopScene) -> LoopScene:
    """Check the whole scene; the first problem raises ``ConfigError`` naming the file and key."""
    f = scene.origin or f"scene {scene.name!r}"
    room = scene.room
    if not all(math.isfinite(v) and 1.5 <= v <= 50.0 for v in room.size_m):
        raise _fail(f"{f} [room]", "size_m", list(room.size_m), "each extent must be within 1.5..50 m")
    if not (math.isfinite(room.rt60_s) and 0.05 <= room.rt60_s <= 3.0):
        raise _fail(f"{f} [room]", "rt60_s", room.rt60_s, "must be within 0.05..3 s")
    if not 0 <= room.max_order <= 30:
        raise _fail(f"{f} [room]", "max_order", room.max_order, "must be within 0..30")
    if not (math.isfinite(room.noise_dbfs) and -120.0 <= room.noise_dbfs <= -10.0):
        raise _fail(f"{f} [room]", "noise_dbfs", room.noise_dbfs, "must be within -120..-10 dBFS")
    if not (math.isfinite(scene.duration_s) and 1.0 <= scene.duration_s <= 600.0):
        raise _fail(f, "duration_s", scene.duration_s, "must be within 1..600 s")
    if scene.library_split not in SPLITS:
        raise _fail(f, "library_split", scene.library_split, f"must be one of {SPLITS}")
    x, y, yaw = scene.robot.start
    lx, ly, lz = room.size_m
    if not (0.3 <= x <= lx - 0.3 and 0.3 <= y <= ly - 0.3 and math.isfinite(yaw)):
        raise _fail(f"{f} [robot]", "start", list(scene.robot.start), f"must be inside the room ({lx} x {ly} m) by 0.3 m")
    if not (0.0 <= scene.robot.base_height_m <= lz - 0.5):
        raise _fail(f"{f} [robot]", "base_height_m", scene.robot.base_height_m, f"must be within 0..{lz - 0.5} m")
    if not scene.sources:
        raise ConfigError(f"{f}: no [[sources]]")
    names: set[str] = set()
    for i, s in enumerate(scene.sources, 1):
        w = f"{f} [[sources]] {i}"
        if not s.name or s.name in names:
            raise _fail(w, "name", s.name, "must be a non-empty name, unique in the scene")
        names.add(s.name)
        if s.role not in ROLES:
            raise _fail(w, "role", s.role, f"unknown role; known: {', '.join(ROLES)}")
        if s.cls not in CLASSES:
            raise _fail(w, "cls", s.cls, f"unknown source class; known: {', '.join(CLASSES)}")
        if s.role == "caller" and s.cls not in CALLER_CLASSES:
            raise _fail(w, "cls", s.cls, f"a caller plays a caller class ({', '.join(CALLER_CLASSES)})")
        if s.role == "competing" and s.cls not in SPEAKER_CLASSES:
            raise _fail(w, "cls", s.cls, f"a competing speaker plays a calm-speech class ({', '.join(SPEAKER_CLASSES)})")
        px, py, pz = s.position_m
        if not all(math.isfinite(v) for v in s.position_m) or not (0.0 < px < lx and 0.0 < py < ly and 0.0 < pz < lz):
            raise _fail(w, "position_m", list(s.position_m), f"outside the room (0..{lx}, 0..{ly}, 0..{lz} m)")
        if math.hypot(px - x, py - y) < 0.6:
            raise _fail(w, "position_m", list(s.position_m), "closer than 0.6 m to the robot's start")
        if not (math.isfinite(s.level_db) and -80.0 <= s.level_db <= 0.0):
            raise _fail(w, "level_db", s.level_db, "must be within -80..0 dBFS")
        if not (0.0 <= s.start_s < scene.duration_s):
            raise _fail(w, "start_s", s.start_s, f"must be within 0..duration_s ({scene.duration_s})")
        if s.stop_s != 0.0 and not (s.start_s < s.stop_s <= scene.duration_s):
            raise _fail(w, "stop_s", s.stop_s, "must be 0 (to the end) or after start_s and within duration_s")
        if s.clip < -1:
            raise _fail(w, "clip", s.clip, "must be -1 (seeded) or a clip index >= 0")
        if s.audio:
            _check_audio(w, audio_path(scene, s))
    if len(scene.by_role("caller")) > 1:
        raise ConfigError(f"{f}: at most one source may have role = \"caller\"")
    return scene


def audio_path(scene: LoopScene, s: SourceSpec) -> Path:
    p = Path(s.audio)
    return p if p.is_absolute() or not scene.origin else Path(scene.origin).parent / p


def _check_audio(where: str, path: Path) -> None:
    import soundfile as sf

    if not path.is_file():
        raise _fail(where, "audio", str(path), "file not found")
    try:
        info = sf.info(str(path))
    except RuntimeError as exc:
        raise _fail(where, "audio", str(path), f"not a readable audio file ({exc})") from None
    if info.samplerate != SAMPLE_RATE:
        raise _fail(where, "audio", str(path), f"sample rate {info.samplerate} Hz; the loop needs {SAMPLE_RATE} Hz")


_TOP = ("description", "duration_s", "seeds", "library_split", "room", "robot", "sources")


def load_scene(path: str | Path) -> LoopScene:
    """A scene TOML file; every problem is a ``ConfigError`` naming the file and key."""
    path = Path(path)
    doc = read_toml(path)
    unknown = sorted(set(doc) - set(_TOP))
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {', '.join(map(repr, unknown))}; known: {', '.join(_TOP)}")
    for table in ("room", "robot"):
        if not isinstance(doc.get(table, {}), dict):
            raise ConfigError(f"{path}: [{table}] must be a table")
    raw_sources = doc.get("sources", [])
    if not isinstance(raw_sources, list) or not all(isinstance(s, dict) for s in raw_sources):
        raise ConfigError(f"{path}: `sources` must be an array of tables ([[sources]])")
    sources = []
    for i, s in enumerate(raw_sources, 1):
        for key in ("name", "role", "cls", "position_m"):
            if key not in s:
                raise ConfigError(f"{path} [[sources]] {i}: `{key}` is required")
        sources.append(from_mapping(SourceSpec, s, f"{path} [[sources]] {i}"))
    head = from_mapping(_Head, {k: doc[k] for k in ("description", "duration_s", "seeds", "library_split") if k in doc}, str(path))
    scene = LoopScene(name=path.stem, room=from_mapping(RoomSpec, doc.get("room", {}), f"{path} [room]"),
                      robot=from_mapping(RobotStart, doc.get("robot", {}), f"{path} [robot]"), sources=tuple(sources),
                      duration_s=head.duration_s, seeds=head.seeds, library_split=head.library_split,
                      description=head.description, origin=str(path))
    return validate(scene)


@dataclasses.dataclass(frozen=True)
class _Head:
    description: str = ""
    duration_s: float = 40.0
    seeds: tuple[int, ...] = (0, 1)
    library_split: str = "val"


def scenes_dir() -> Path:
    """The shipped scene files (package data)."""
    return Path(__file__).resolve().parent / "scenes"


def shipped_scenes() -> list[str]:
    return sorted(p.stem for p in scenes_dir().glob("*.toml"))


def resolve_scene(name_or_path: str) -> LoopScene:
    """A shipped scene by name, or a TOML file by path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return load_scene(p)
    q = scenes_dir() / f"{name_or_path}.toml"
    if not q.is_file():
        raise ConfigError(f"no scene {name_or_path!r}: not a file, and not a shipped scene ({', '.join(shipped_scenes())})")
    return load_scene(q)
