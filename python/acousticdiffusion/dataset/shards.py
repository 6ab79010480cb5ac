"""Sharded on-disk datasets: deterministic, resumable, parallel, schedulable with ``--shard i/n``.

Window i of a split depends only on (seed, split, i): its scene seed is drawn from
``SeedSequence([seed, split, i])``, so shards can be made in any order, on any machine, and the same
seed gives the same bytes. A shard is one safetensors file (arrays of ``windows.layout.ARRAYS`` with
a leading window axis; metadata: layout version, split, seed, shard index, config hash) written
atomically; a rerun skips shards that load and match, so a killed run resumes without losing
finished shards. ``manifest.json`` (config, seeds, layout version, shard hashes, composition) is
written once every shard of the split is complete.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.dataset.config import (
    VAL_COMPETING_FEMALE,
    VAL_COMPETING_MALE,
    VAL_FEMALE,
    VAL_MALE,
    VAL_NO_CALLER,
    VAL_WINDOWS,
    SynthConfig,
)
from acousticdiffusion.dataset.stbytes import save_bytes
from acousticdiffusion.errors import DatasetError
from acousticdiffusion.scenes.library import Library, get_library
from acousticdiffusion.scenes.scene import Recipe, sample_scene
from acousticdiffusion.windows import layout as L

log = logging.getLogger(__name__)
SPLITS = {"train": 0, "val": 1}
MANIFEST = "manifest.json"


def val_plan(seed: int) -> list[Recipe]:
    """The paper's validation composition, in a seeded order."""
    plan = ([Recipe("female", True)] * VAL_COMPETING_FEMALE + [Recipe("female", False)] * (VAL_FEMALE - VAL_COMPETING_FEMALE)
            + [Recipe("male", True)] * VAL_COMPETING_MALE + [Recipe("male", False)] * (VAL_MALE - VAL_COMPETING_MALE)
            + [Recipe(None, False)] * VAL_NO_CALLER)
    assert len(plan) == VAL_WINDOWS
    order = np.random.default_rng([seed, 414]).permutation(len(plan))
    return [plan[i] for i in order]


def scene_seed(seed: int, split: str, i: int) -> int:
    return int(np.random.SeedSequence([seed, SPLITS[split], i]).generate_state(1, dtype=np.uint64)[0] >> 1)


def make_window(cfg: SynthConfig, library: Library, seed: int, split: str, i: int, recipe: Recipe | None) -> dict[str, np.ndarray]:
    from acousticdiffusion.dataset.episode import simulate_episode
    from acousticdiffusion.dataset.recognition import recognition_stats
    from acousticdiffusion.dataset.windows import batch_inputs, supervision

    counts = {c: library.count(c) for c in library.audio}
    scene_cfg = dataclasses.replace(cfg.scene, p_caller_silent_end=0.0) if split == "val" else cfg.scene
    scene = sample_scene(scene_cfg, counts, scene_seed(seed, split, i), i, recipe)
    ep = simulate_episode(scene, library, cfg.sim, cfg.expert, cfg.odas, recognition=recognition_stats(cfg.recognition))
    inputs = batch_inputs(ep, cfg.windows, cfg.odas, library.speech_threshold, library.beta, cfg.lidar)
    arrays = dict(inputs.arrays)
    arrays.update(supervision(ep, inputs, cfg.expert))
    return arrays


@dataclasses.dataclass(frozen=True)
class Plan:
    cfg: SynthConfig
    split: str
    seed: int
    windows: int

    @property
    def shard_size(self) -> int:
        return self.cfg.dataset.shard_size

    @property
    def shards(self) -> int:
        return max(1, math.ceil(self.windows / self.shard_size))

    def shard_range(self, j: int) -> range:
        return range(j * self.shard_size, min((j + 1) * self.shard_size, self.windows))

    def shard_name(self, j: int) -> str:
        return f"{self.split}-{j:05d}-of-{self.shards:05d}.safetensors"

    def metadata(self, j: int) -> dict[str, str]:
        return {"layout_version": L.LAYOUT_VERSION, "split": self.split, "seed": str(self.seed), "shard": str(j),
                "shards": str(self.shards), "windows": str(len(self.shard_range(j))), "config_hash": self.cfg.content_hash()}

    def recipes(self) -> list[Recipe] | None:
        return val_plan(self.seed) if self.split == "val" else None


def make_plan(cfg: SynthConfig, split: str, seed: int, windows: int | None) -> Plan:
    if split not in SPLITS:
        raise DatasetError(f"--split must be one of {sorted(SPLITS)}, got {split!r}")
    if split == "val":
        if windows not in (None, VAL_WINDOWS):
            raise DatasetError(f"the val split has exactly the paper's {VAL_WINDOWS} windows; got --windows {windows}")
        windows = VAL_WINDOWS
    if windows is None or windows < 1:
        raise DatasetError(f"--windows must be >= 1 for the {split} split, got {windows}")
    return Plan(cfg, split, seed, windows)


def build_shard(plan: Plan, library: Library, j: int) -> bytes:
    recipes = plan.recipes()
    rows = [make_window(plan.cfg, library, plan.seed, plan.split, i, recipes[i] if recipes else None) for i in plan.shard_range(j)]
    tensors = {}
    for name, (shape, dtype) in L.ARRAYS.items():
        tensors[name] = np.ascontiguousarray(np.stack([np.asarray(r[name], dtype=dtype).reshape(shape) for r in rows]))
    return save_bytes(tensors, plan.metadata(j))


def read_shard(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    from safetensors import safe_open
    from safetensors.numpy import load_file

    with safe_open(str(path), framework="numpy") as fh:
        meta = dict(fh.metadata() or {})
    L.check_layout_version(meta.get("layout_version"), str(path))
    return load_file(str(path)), meta


def shard_valid(plan: Plan, path: Path, j: int) -> bool:
    """Complete and made with this plan (layout, split, seed, config)."""
    if not path.is_file():
        return False
    try:
        arrays, meta = read_shard(path)
    except Exception as exc:
        log.warning("shard %s is unreadable (%s): it will be rebuilt", path.name, exc)
        return False
    if meta != plan.metadata(j):
        log.warning("shard %s was made with another plan: it will be rebuilt", path.name)
        return False
    n = len(plan.shard_range(j))
    return all(arrays.get(k) is not None and arrays[k].shape == (n, *s) for k, (s, _d) in L.ARRAYS.items())


_WORKER: dict[str, Any] = {}


def _worker_init(plan: Plan) -> None:
    _WORKER["plan"] = plan
    _WORKER["library"] = get_library(plan.cfg.library, plan.split)


def _worker_shard(args: tuple[str, int]) -> tuple[int, int]:
    out, j = args
    plan: Plan = _WORKER["plan"]
    atomic.write_bytes(Path(out) / plan.shard_name(j), build_shard(plan, _WORKER["library"], j))
    return j, len(plan.shard_range(j))


def composition(arrays: Sequence[dict[str, np.ndarray]]) -> dict[str, int]:
    hc = np.concatenate([a["has_caller"] for a in arrays])
    voice = np.concatenate([a["caller_voice"] for a in arrays])
    comp = np.concatenate([a["has_competing"] for a in arrays])
    dis = np.concatenate([a["distractor_class"] for a in arrays])
    out = {"windows": int(hc.size), "caller": int(hc.sum()), "female": int((voice == L.VOICE_FEMALE).sum()),
           "male": int((voice == L.VOICE_MALE).sum()), "competing": int(comp.sum()), "no_caller": int((hc == 0).sum())}
    for c, name in enumerate(L.DISTRACTOR_CLASSES, start=1):
        out[f"windows_with_{name}"] = int((dis == c).any(axis=1).sum())
    return out


def generate(cfg: SynthConfig, out: Path, split: str, seed: int, windows: int | None, shard: tuple[int, int] = (0, 1),
             workers: int = 1, progress: bool = True) -> dict[str, Any]:
    """Make the missing shards of this process's share; write the manifest once the split is complete."""
    plan = make_plan(cfg, split, seed, windows)
    i, n = shard
    if not (n >= 1 and 0 <= i < n):
        raise DatasetError(f"--shard must be i/n with 0 <= i < n, got {i}/{n}")
    if workers < 1:
        raise DatasetError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    library = get_library(cfg.library, split)  # built once here, before any worker
    mine = [j for j in range(plan.shards) if j % n == i]
    todo = [j for j in mine if not shard_valid(plan, out / plan.shard_name(j), j)]
    log.info("%s split: %d windows in %d shards; this process: %d shards, %d to make", split, plan.windows, plan.shards, len(mine), len(todo))
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=sum(len(plan.shard_range(j)) for j in todo), unit="window", desc=f"synth {split}")
        except ImportError:
            bar = None
    if workers == 1 or len(todo) <= 1:
        for j in todo:
            atomic.write_bytes(out / plan.shard_name(j), build_shard(plan, library, j))
            if bar is not None:
                bar.update(len(plan.shard_range(j)))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork"), initializer=_worker_init, initargs=(plan,)) as ex:
            for _j, cnt in ex.map(_worker_shard, [(str(out), j) for j in todo]):
                if bar is not None:
                    bar.update(cnt)
    if bar is not None:
        bar.close()
    result: dict[str, Any] = {"split": split, "windows": plan.windows, "shards": plan.shards, "made": len(todo), "complete": False}
    if all(shard_valid(plan, out / plan.shard_name(j), j) for j in range(plan.shards)):
        result["complete"] = True
        result["manifest"] = str(write_manifest(plan, out, library))
    return result


def write_manifest(plan: Plan, out: Path, library: Library) -> Path:
    shards, arrays = [], []
    for j in range(plan.shards):
        p = out / plan.shard_name(j)
        data = p.read_bytes()
        a, _meta = read_shard(p)
        arrays.append(a)
        shards.append({"file": p.name, "windows": len(plan.shard_range(j)), "sha256": hashlib.sha256(data).hexdigest()})
    manifest = {
        "format": "acousticdiffusion-dataset", "layout_version": L.LAYOUT_VERSION, "split": plan.split, "seed": plan.seed,
        "windows": plan.windows, "shard_size": plan.shard_size, "config": plan.cfg.as_dict(), "config_hash": plan.cfg.content_hash(),
        "library_key": library.key, "recognizer_backend": library.recognizer_backend,
        "speech_threshold": library.speech_threshold, "beta": library.beta,
        "composition": composition(arrays), "shards": shards,
    }
    return atomic.write_json(out / MANIFEST, manifest)


def load_dataset(folder: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Manifest and all windows (arrays concatenated); a layout mismatch is a ``LayoutError``."""
    folder = Path(folder)
    mpath = folder / MANIFEST
    if not mpath.is_file():
        raise DatasetError(f"{folder}: no {MANIFEST} (is the split complete? rerun acousticdiffusion synth to finish it)")
    manifest = json.loads(mpath.read_text())
    L.check_layout_version(manifest.get("layout_version"), str(mpath))
    parts = [read_shard(folder / s["file"])[0] for s in manifest["shards"]]
    return manifest, {k: np.concatenate([p[k] for p in parts]) for k in L.ARRAYS}
