"""The labelled corpus of real odaslive output (``acousticdiffusion odas-corpus``).

Scene ``i`` of a corpus is drawn from ``(seed, i)``: a shoebox room (RT60 0.2-0.8 s), the robot
still, turning in place or driving an arc, 1-3 sources (the ``i``-th class of ``CLASS_CYCLE`` always
among them, so every class is covered evenly), levels and distances over a range. One scene in five
is ``val`` (its sources play the val library's clips; ``split_of`` puts every class in both splits),
the rest ``fit`` (train library clips). Each
scene runs through the loop in lock-step with a real odaslive and no controller; what is kept per
scene, in ``scenes/<id>/``:

* ``ssl.json.xz``, ``sst.json.xz``: odaslive's SSL and SST streams byte for byte (xz);
* ``separated.flac``: its separated audio, 4 channels = SST slots, 16-bit, 16 kHz (lossless);
* ``truth.json``: the room, every source (class, role, position, level, clip, active interval), the
  robot's poses every 0.1 s, and per SST track the source it follows by direction (or none).

A scene folder appears only complete (written beside, then renamed), so an interrupted run resumes
where it stopped; ``manifest.json`` lists the scenes with their split and counts.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import lzma
import math
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.angles import wrap
from acousticdiffusion.closedloop.corpus import check_corpus_size, manifest, scene_entry, scene_folders
from acousticdiffusion.odasloop.robot import ScriptedMotion
from acousticdiffusion.odasloop.scene import LoopScene, RobotStart, RoomSpec, SourceSpec, validate
from acousticdiffusion.scenes.library import CALLER_CLASSES, CLASSES, SPEAKER_CLASSES

log = logging.getLogger(__name__)

FORMAT = "acousticdiffusion-odas-corpus/1"
CLASS_CYCLE = CLASSES
"""Scene i always contains class CLASS_CYCLE[i % len]."""
VAL_EVERY = 5


@dataclasses.dataclass(frozen=True)
class CorpusSpec:
    scenes: int = 64
    seed: int = 0
    duration_s: float = 12.0

    def __post_init__(self) -> None:
        check_corpus_size("CorpusSpec", self.scenes, self.duration_s)


def split_of(i: int) -> str:
    """One scene in ``VAL_EVERY`` is ``val``; the val slot shifts by one every ten scenes, so every
    class (scene i holds class i mod 10) is in both splits (within every 50 scenes)."""
    return "val" if (i % 10 + i // 10) % VAL_EVERY == VAL_EVERY - 1 else "fit"


def role_of(cls: str) -> str:
    return "caller" if cls in CALLER_CLASSES else "competing" if cls in SPEAKER_CLASSES else "distractor"


def sample_scene(i: int, spec: CorpusSpec) -> tuple[LoopScene, ScriptedMotion]:
    """Scene ``i`` of the corpus (deterministic in ``(spec.seed, i)``)."""
    rng = np.random.default_rng([spec.seed, i, 7])
    n_src = 1 + i % 3
    classes = [CLASS_CYCLE[i % len(CLASS_CYCLE)]]
    while len(classes) < n_src:
        c = str(rng.choice(CLASSES))
        if c in classes or (role_of(c) == "caller" and any(role_of(k) == "caller" for k in classes)):
            continue
        classes.append(c)
    room = RoomSpec(size_m=(round(float(rng.uniform(4.5, 10.0)), 2), round(float(rng.uniform(4.0, 8.0)), 2),
                            round(float(rng.uniform(2.5, 3.5)), 2)),
                    rt60_s=round(float(rng.uniform(0.2, 0.8)), 2), max_order=8,
                    noise_dbfs=round(float(rng.uniform(-65.0, -55.0)), 1))
    lx, ly, lz = room.size_m
    kind = ("still", "still", "turn", "drive")[i % 4]
    motion = ScriptedMotion(kind, v=round(float(rng.uniform(0.1, 0.3)), 2) if kind == "drive" else 0.0,
                            w=round(float(rng.choice([-1, 1]) * rng.uniform(0.15, 0.5)), 2) if kind == "turn"
                            else round(float(rng.uniform(-0.15, 0.15)), 2) if kind == "drive" else 0.0)
    start = (round(float(rng.uniform(1.0, lx - 1.0)), 2), round(float(rng.uniform(1.0, ly - 1.0)), 2),
             round(float(rng.uniform(-math.pi, math.pi)), 3))
    sources: list[SourceSpec] = []
    for k, cls in enumerate(classes):
        for _ in range(500):
            r, a = float(rng.uniform(1.0, 6.0)), float(rng.uniform(-math.pi, math.pi))
            x, y = start[0] + r * math.cos(a), start[1] + r * math.sin(a)
            if not (0.4 < x < lx - 0.4 and 0.4 < y < ly - 0.4):
                continue
            if any(abs(wrap(a - math.atan2(s.position_m[1] - start[1], s.position_m[0] - start[0])))
                   < math.radians(30.0) for s in sources):
                continue
            break
        else:
            raise RuntimeError(f"corpus scene {i}: no free place for source {k} ({cls})")
        sources.append(SourceSpec(name=f"{cls}_{k}", role=role_of(cls), cls=cls,
                                  position_m=(round(x, 2), round(y, 2), round(float(rng.uniform(0.3, min(1.8, lz - 0.3))), 2)),
                                  level_db=round(float(rng.uniform(-32.0, -20.0)), 1),
                                  start_s=round(float(rng.uniform(0.0, 2.0)), 2)))
    scene = LoopScene(name=f"{i:04d}", room=room, robot=RobotStart(start=start, base_height_m=0.2), sources=tuple(sources),
                      duration_s=spec.duration_s, seeds=(i,), library_split="val" if split_of(i) == "val" else "train",
                      description=f"corpus scene {i}: {', '.join(classes)}; array {kind}")
    return validate(scene), motion


def _pack(trial_dir: Path, dest: Path, scene: LoopScene, motion: ScriptedMotion, result: dict[str, Any], i: int) -> None:
    import soundfile as sf

    cap = trial_dir / "odas-run0"
    for name in ("ssl.json", "sst.json"):
        (dest / f"{name}.xz").write_bytes(lzma.compress((cap / name).read_bytes(), preset=9 | lzma.PRESET_EXTREME))
    raw = np.frombuffer((cap / "separated.raw").read_bytes(), dtype="<i2").reshape(-1, 4)
    sf.write(str(dest / "separated.flac"), raw, 16000, format="FLAC", subtype="PCM_16")
    truth = json.loads((cap / "truth.json").read_text())
    truth.update({"format": FORMAT, "index": i, "split": split_of(i), "library_split": scene.library_split,
                  "duration_s": scene.duration_s, "motion": dataclasses.asdict(motion),
                  "robot_start": list(scene.robot.start), "odas_accuracy": result["odas"],
                  "odas_restarts": result["odas_restarts"], "render_cpu_s_per_audio_s": result["render_cpu_s_per_audio_s"],
                  "clipped_samples": result["clipped_samples"], "poses": result["poses"],
                  "separated_hops": int(raw.shape[0] // 128)})
    truth.pop("odometry", None)  # the poses above, on the same time base
    (dest / "truth.json").write_text(json.dumps(truth, indent=1))


def record_scene(i: int, spec: CorpusSpec, root: Path, binary: Path) -> dict[str, Any]:
    """Record scene ``i`` into ``root/scenes/<id>`` (atomically: a complete folder or none)."""
    from acousticdiffusion.odasloop.trial import TrialSettings, run_trial

    scene, motion = sample_scene(i, spec)
    final = root / "scenes" / scene.name
    with atomic.folder(final) as pack, \
            tempfile.TemporaryDirectory(prefix=f".{scene.name}-trial-", dir=final.parent) as scratch:
        trial = Path(scratch) / "trial"
        result = run_trial(scene, TrialSettings(controller="none", pace="lockstep", seed=i, motion=motion), trial, binary)
        if result["odas_restarts"]:
            raise RuntimeError(f"odaslive crashed {result['odas_restarts']} time(s) on corpus scene {i}; not kept")
        _pack(trial, pack, scene, motion, result, i)
    return scene_entry(final)


def write_manifest(root: Path, spec: CorpusSpec) -> dict[str, Any]:
    man = manifest(FORMAT, dataclasses.asdict(spec), [scene_entry(p) for p in scene_folders(root)])
    atomic.write_json(root / "manifest.json", man)
    return man


def build_corpus(root: Path, spec: CorpusSpec, binary: Path, only: list[int] | None = None) -> dict[str, Any]:
    """Record every missing scene (resumable), printing progress; then the manifest."""
    todo = [i for i in (only if only is not None else range(spec.scenes))
            if not (root / "scenes" / f"{i:04d}" / "truth.json").is_file()]
    log.info("corpus %s: %d of %d scenes to record", root, len(todo), spec.scenes if only is None else len(only))
    t0 = time.monotonic()
    for n, i in enumerate(todo, 1):
        t1 = time.monotonic()
        e = record_scene(i, spec, root, binary)
        el = time.monotonic() - t0
        print(f"[{n}/{len(todo)}] scene {e['id']} {e['split']}: {'+'.join(e['classes'])}, {e['motion']}, "
              f"RT60 {e['rt60_s']} s, {e['tracks']} tracks ({e['tracks_labelled']} labelled), {e['bytes'] / 1e3:.0f} kB, "
              f"{time.monotonic() - t1:.1f} s; ETA {el / n * (len(todo) - n) / 60:.1f} min", flush=True)
    return write_manifest(root, spec)


@dataclasses.dataclass
class CorpusScene:
    """One corpus scene read back: odaslive's bytes, the separated audio (hops, 128, 4) int16, truth."""

    folder: Path
    ssl: bytes
    sst: bytes
    separated: np.ndarray
    truth: dict[str, Any]


def read_scene(folder: str | Path) -> CorpusScene:
    import soundfile as sf

    folder = Path(folder)
    audio, rate = sf.read(str(folder / "separated.flac"), dtype="int16", always_2d=True)
    if rate != 16000 or audio.shape[1] != 4:
        raise ValueError(f"{folder / 'separated.flac'}: expected 4 channels at 16000 Hz, got {audio.shape[1]} at {rate}")
    return CorpusScene(folder, lzma.decompress((folder / "ssl.json.xz").read_bytes()),
                       lzma.decompress((folder / "sst.json.xz").read_bytes()), audio, json.loads((folder / "truth.json").read_text()))


def to_capture(folder: str | Path, dest: str | Path) -> Path:
    """A corpus scene as a capture folder (``ssl.json``, ``sst.json``, ``separated.raw``, ``truth.json``
    with the robot's odometry), which ``acousticdiffusion replay`` and ``read_capture`` read."""
    sc = read_scene(folder)
    dest = Path(dest)
    atomic.write_bytes(dest / "ssl.json", sc.ssl)
    atomic.write_bytes(dest / "sst.json", sc.sst)
    atomic.write_bytes(dest / "separated.raw", sc.separated.astype("<i2").tobytes())
    truth = dict(sc.truth)
    truth["odometry"] = truth.pop("poses")
    atomic.write_json(dest / "truth.json", truth)
    return dest


def copy_slice(root: Path, dest: Path, ids: list[str]) -> None:
    """Copy scenes ``ids`` of corpus ``root`` to ``dest`` (the CI slice) with a manifest of them."""
    man = json.loads((root / "manifest.json").read_text())
    for i in ids:
        src = root / "scenes" / i
        if not src.is_dir():
            raise FileNotFoundError(f"{src}: no such corpus scene")
        shutil.copytree(src, dest / "scenes" / i, dirs_exist_ok=True)
    sub = {**man, "scenes": [e for e in man["scenes"] if e["id"] in ids], "slice_of": str(root)}
    atomic.write_json(dest / "manifest.json", sub)
