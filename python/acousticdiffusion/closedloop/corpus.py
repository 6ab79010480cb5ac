"""The emulated corpus: the closed-loop world's own separated tracks, in the real-ODAS corpus's format
(``acousticdiffusion emulated-corpus``; docs/corpus.md, "The emulated corpus").

The recognizer's corpus fit (``fit-recognizer --corpus``) learns from real odaslive tracks, where
reverberation and leakage make every channel voice-like. The emulator (``odas-emulate --simulate``,
the demo) separates differently: a slot carries its source's clean library clip plus -30 dB of the
others. A head fitted on real tracks alone reads that clean laughter as speech. This module writes
the emulator's tracks as one more fit source, in the format ``recognizer.fit.corpus_tracks`` reads:

* ``scenes/<id>/sst.json.xz``, ``ssl.json.xz``: the simulator's SST and SSL messages (ODAS's bytes);
* ``scenes/<id>/separated.flac``: its separated audio, 4 channels = SST slots, 16-bit, 16 kHz;
* ``scenes/<id>/truth.json``: every source (class, role, position, clip, RMS level of its signal) and
  per SST track the source it follows (``None`` for a phantom), the robot's poses every 0.1 s.

Scene ``i`` is ``make_scene`` of the dataset's scene sampler on seed ``(seed, i)``, with a recipe that
cycles through a female or male caller, with or without a competing talker, and no caller; its
distractors and obstacles are the sampler's. The robot stands still, turns in place or drives an arc
(``MOTIONS[i % 4]``). ``split = "fit"`` plays the train library's clips, ``"val"`` the val library's
(the demo's), so a fit never hears the clips the demo plays. A scene folder appears only complete
(written beside, then renamed): an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import lzma
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.closedloop.world import ClosedLoopWorld, make_scene
from acousticdiffusion.dataset.config import SynthConfig
from acousticdiffusion.scenes.library import Library
from acousticdiffusion.sim.doa import PHANTOM
from acousticdiffusion.sim.odas_format import ssl_messages, sst_messages

log = logging.getLogger(__name__)

FORMAT = "acousticdiffusion-emulated-corpus/1"
RECIPES: tuple[tuple[str | None, bool], ...] = (("female", False), ("male", False), ("female", True), ("male", True),
                                                (None, False))
"""Scene i's recipe is RECIPES[i % 5]: (caller voice or None, competing calm talker)."""
MOTIONS = ("still", "still", "turn", "drive")
SPLITS = {"fit": "train", "val": "val"}
"""Corpus split -> the library split whose clips it plays."""
CHUNK_HOPS = 25  # 0.2 s of hops per world step
POSE_EVERY_S = 0.1


def check_corpus_size(name: str, scenes: int, duration_s: float) -> None:
    """A corpus spec's scene count (>= 1) and scene length (2..120 s), or a ValueError naming ``name``."""
    if scenes < 1:
        raise ValueError(f"{name}.scenes = {scenes}: must be >= 1")
    if not 2.0 <= duration_s <= 120.0:
        raise ValueError(f"{name}.duration_s = {duration_s}: must be within 2..120 s")


@dataclasses.dataclass(frozen=True)
class EmulatedCorpusSpec:
    scenes: int = 200
    seed: int = 0
    duration_s: float = 12.0
    split: str = "fit"

    def __post_init__(self) -> None:
        check_corpus_size("EmulatedCorpusSpec", self.scenes, self.duration_s)
        if self.split not in SPLITS:
            raise ValueError(f"EmulatedCorpusSpec.split = {self.split!r}: must be one of {sorted(SPLITS)}")


@dataclasses.dataclass(frozen=True)
class Motion:
    kind: str  # still | turn | drive
    v: float
    w: float

    def command(self) -> Callable[[tuple[float, float, float]], tuple[float, float]]:
        return lambda pose: (self.v, self.w)


def scene_motion(i: int, spec: EmulatedCorpusSpec) -> Motion:
    """The robot's scripted motion in scene ``i`` (deterministic in ``(spec.seed, i)``)."""
    rng = np.random.default_rng([spec.seed, i, 11])
    kind = MOTIONS[i % len(MOTIONS)]
    if kind == "turn":
        return Motion(kind, 0.0, round(float(rng.choice([-1, 1]) * rng.uniform(0.15, 0.5)), 2))
    if kind == "drive":
        return Motion(kind, round(float(rng.uniform(0.1, 0.3)), 2), round(float(rng.uniform(-0.15, 0.15)), 2))
    return Motion(kind, 0.0, 0.0)


def scene_seed(i: int, spec: EmulatedCorpusSpec) -> int:
    """The scene sampler's seed of scene ``i``, drawn from ``(spec.seed, i)``."""
    return int(np.random.default_rng([spec.seed, i, 13]).integers(1, 2**31 - 1))


def _level_db(library: Library, cls: str, clip: int, level: float) -> float:
    x = library.audio[cls][clip].astype(np.float64) * level
    return round(20.0 * math.log10(max(float(np.sqrt(np.mean(x**2))), 1e-9)), 1)


def simulate_scene(i: int, spec: EmulatedCorpusSpec, cfg: SynthConfig, library: Library) -> tuple[dict[str, Any], list[bytes], list[bytes], np.ndarray]:
    """Run scene ``i`` through the closed-loop world: (truth, SSL messages, SST messages, separated (hops, 4) int16)."""
    if library.split != SPLITS[spec.split]:
        raise ValueError(f"emulated corpus split {spec.split!r} plays the {SPLITS[spec.split]!r} library, got {library.split!r}")
    caller, competing = RECIPES[i % len(RECIPES)]
    scene = make_scene(cfg, library, scene_seed(i, spec), caller, competing)
    motion = scene_motion(i, spec)
    world = ClosedLoopWorld(scene, library, cfg, with_audio=True)
    n_total = int(round(spec.duration_s / world.hop_s))
    ssl: list[bytes] = []
    sst: list[bytes] = []
    audio: list[np.ndarray] = []
    poses: list[list[float]] = []
    pose_every = max(1, int(round(POSE_EVERY_S / world.hop_s)))
    stream = None
    while world.hop < n_total:
        chunk = world.advance(min(CHUNK_HOPS, n_total - world.hop), motion.command())
        stream = chunk.stream
        ssl += ssl_messages(stream)
        sst += sst_messages(stream)
        assert stream.separated is not None  # with_audio: the world sends silence for a scene without sources
        audio.append(stream.separated.transpose(0, 2, 1).reshape(-1, stream.separated.shape[1]))
        for ts, p in zip(chunk.timestamps.tolist(), chunk.poses.tolist()):
            if (ts - 1) % pose_every == 0:
                poses.append([round((ts - 1) * world.hop_s, 3), *(round(float(v), 4) for v in p)])
    assert stream is not None
    names = [f"{s.cls}_{k}" for k, s in enumerate(scene.sources)]
    sources = [{"name": names[k], "cls": s.cls, "role": s.role, "clip": s.clip, "position_m": [s.x, s.y, s.height],
                "level_db": _level_db(library, s.cls, s.clip, s.level), "start_s": 0.0}
               for k, s in enumerate(scene.sources)]
    tracks = {str(tid): {"source": None if src == PHANTOM else names[src], "duplicate": tid in stream.duplicates}
              for tid, src in sorted(stream.track_source.items())}
    truth = {"format": FORMAT, "index": i, "split": spec.split, "library_split": library.split,
             "scene_seed": scene.seed, "duration_s": spec.duration_s, "motion": dataclasses.asdict(motion),
             "robot_start": list(scene.start), "sources": sources,
             "obstacles": [dataclasses.asdict(o) for o in scene.obstacles], "tracks": tracks, "poses": poses,
             "blocked_hops": world.blocked_hops, "separated_hops": n_total,
             "leakage_db": cfg.sim.leakage_db}
    return truth, ssl, sst, np.concatenate(audio).astype(np.int16)


def record_scene(i: int, spec: EmulatedCorpusSpec, root: Path, cfg: SynthConfig, library: Library) -> dict[str, Any]:
    """Write scene ``i`` to ``root/scenes/<id>`` atomically (a complete folder or none); its manifest entry."""
    import soundfile as sf

    truth, ssl, sst, audio = simulate_scene(i, spec, cfg, library)
    final = root / "scenes" / f"{i:04d}"
    with atomic.folder(final) as work:
        (work / "ssl.json.xz").write_bytes(lzma.compress(b"".join(ssl), preset=6))
        (work / "sst.json.xz").write_bytes(lzma.compress(b"".join(sst), preset=6))
        sf.write(str(work / "separated.flac"), audio, 16000, format="FLAC", subtype="PCM_16")
        (work / "truth.json").write_text(json.dumps(truth, indent=1))
    return scene_entry(final)


def scene_entry(folder: Path) -> dict[str, Any]:
    """A scene's manifest entry (this corpus's and the real-ODAS corpus's, whose scenes have a room)."""
    t = json.loads((folder / "truth.json").read_text())
    tracks = t.get("tracks") or {}
    room = {"rt60_s": t["room"]["rt60_s"]} if t.get("room") else {}
    return {"id": folder.name, "split": t["split"], "classes": [s["cls"] for s in t["sources"]],
            "motion": t["motion"]["kind"], **room, "duration_s": t["duration_s"], "tracks": len(tracks),
            "tracks_labelled": sum(1 for v in tracks.values() if v["source"]),
            "bytes": sum(p.stat().st_size for p in folder.iterdir())}


def manifest(fmt: str, spec: dict[str, Any], entries: list[dict[str, Any]]) -> dict[str, Any]:
    """A corpus's ``manifest.json`` (this one's and the real-ODAS corpus's): its scenes' entries, the
    totals and per class the scenes of each split."""
    counts: dict[str, dict[str, int]] = {}
    for e in entries:
        for c in e["classes"]:
            counts.setdefault(c, {"fit": 0, "val": 0})[e["split"]] += 1
    return {"format": fmt, "spec": spec, "scenes": entries,
           "totals": {"scenes": len(entries), "fit": sum(e["split"] == "fit" for e in entries),
                      "val": sum(e["split"] == "val" for e in entries), "bytes": sum(e["bytes"] for e in entries),
                      "audio_s": sum(e["duration_s"] for e in entries), "tracks": sum(e["tracks"] for e in entries),
                      "tracks_labelled": sum(e["tracks_labelled"] for e in entries)},
           "class_counts": counts}


def scene_folders(root: Path) -> list[Path]:
    """The complete scene folders of a corpus (a folder being written starts with a dot)."""
    return [p for p in sorted((root / "scenes").iterdir()) if p.is_dir() and not p.name.startswith(".")]


def write_manifest(root: Path, spec: EmulatedCorpusSpec) -> dict[str, Any]:
    man = manifest(FORMAT, dataclasses.asdict(spec), [scene_entry(p) for p in scene_folders(root)])
    atomic.write_json(root / "manifest.json", man)
    return man


def check_resumable(root: Path, spec: EmulatedCorpusSpec) -> None:
    """Refuse a folder that holds another corpus, or this one recorded with another spec."""
    man = root / "manifest.json"
    if not man.is_file():
        return
    old = json.loads(man.read_text())
    if old.get("format") != FORMAT:
        raise ValueError(f"{root}: manifest.json format {old.get('format')!r} is not an emulated corpus ({FORMAT}); "
                         "choose another --out")
    prev = old.get("spec", {})
    for key in ("seed", "duration_s", "split"):
        if prev.get(key) != getattr(spec, key):
            raise ValueError(f"{root}: recorded with {key} = {prev.get(key)!r}, asked for {getattr(spec, key)!r}; "
                             "a corpus holds one spec (choose another --out)")


def build_emulated_corpus(root: Path, spec: EmulatedCorpusSpec, cfg: SynthConfig, library: Library,
                          progress: bool = True) -> dict[str, Any]:
    """Write every missing scene of ``spec`` (resumable), then the manifest."""
    check_resumable(root, spec)
    todo = [i for i in range(spec.scenes) if not (root / "scenes" / f"{i:04d}" / "truth.json").is_file()]
    log.info("emulated corpus %s: %d of %d scenes to write", root, len(todo), spec.scenes)
    it: Any = todo
    if progress and todo:
        from tqdm import tqdm

        it = tqdm(todo, desc=f"emulated {spec.split} scenes", unit="scene")
    t0 = time.monotonic()
    for i in it:
        e = record_scene(i, spec, root, cfg, library)
        log.debug("scene %s: %s, %s, %d tracks (%d labelled)", e["id"], "+".join(e["classes"]), e["motion"], e["tracks"],
                  e["tracks_labelled"])
    if todo:
        log.info("wrote %d scenes in %.0f s", len(todo), time.monotonic() - t0)
    return write_manifest(root, spec)
