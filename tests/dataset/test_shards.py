"""``acousticdiffusion synth``: same seed same bytes, resumable, sharded, parallel, the paper's val split."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from synth_helpers import REPO, cache_dir, needs_espeak, small_config, write_config

from acousticdiffusion.dataset.config import VAL_WINDOWS
from acousticdiffusion.dataset.shards import DatasetError, generate, load_dataset, read_shard, val_plan
from acousticdiffusion.scenes.library import get_library
from acousticdiffusion.windows import layout as L

pytestmark = needs_espeak


@pytest.fixture(scope="module")
def cfg(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    c = small_config(cache_dir(tmp_path_factory), shard_size=3)
    get_library(c.library, "train")
    return c


def _files(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


def test_same_seed_same_bytes_and_another_seed_differs(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    a = generate(cfg, tmp_path / "a", "train", 11, 7, progress=False)
    generate(cfg, tmp_path / "b", "train", 11, 7, progress=False)
    generate(cfg, tmp_path / "c", "train", 12, 7, progress=False)
    assert a["complete"] and a["shards"] == 3
    fa, fb, fc = _files(tmp_path / "a"), _files(tmp_path / "b"), _files(tmp_path / "c")
    assert fa == fb
    assert fa.keys() == fc.keys() and all(fa[k] != fc[k] for k in fa)
    manifest, arrays = load_dataset(tmp_path / "a")
    assert manifest["layout_version"] == L.LAYOUT_VERSION and manifest["seed"] == 11 and manifest["windows"] == 7
    assert manifest["config"]["sim"]["track_alpha"] == cfg.sim.track_alpha
    for name, (shape, dtype) in L.ARRAYS.items():
        assert arrays[name].shape == (7, *shape) and arrays[name].dtype == np.dtype(dtype)
    assert np.isfinite(arrays["bev"]).all() and np.isfinite(arrays["target"]).all()


def test_resume_rebuilds_only_missing_or_corrupt_shards(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "d"
    generate(cfg, out, "train", 5, 8, progress=False)
    ref = _files(out)
    shards = sorted(p for p in out.iterdir() if p.suffix == ".safetensors")
    shards[0].unlink()  # lost
    data = shards[1].read_bytes()
    shards[1].write_bytes(data[: len(data) // 2])  # killed mid-write without the atomic rename
    (out / "manifest.json").unlink()
    r = generate(cfg, out, "train", 5, 8, progress=False)
    assert r["made"] == 2 and r["complete"]
    assert _files(out) == ref
    assert generate(cfg, out, "train", 5, 8, progress=False)["made"] == 0


def test_killed_subprocess_resumes_to_the_same_result(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    conf = write_config(dataclasses.replace(cfg, dataset=dataclasses.replace(cfg.dataset, shard_size=2)), tmp_path / "synth.toml")
    ref_dir, out = tmp_path / "ref", tmp_path / "run"
    cmd = [sys.executable, "-m", "acousticdiffusion.cli", "synth", "--windows", "10", "--seed", "4", "--config", str(conf), "--no-progress"]
    env = dict(os.environ, PYTHONPATH=str(REPO / "python"))
    subprocess.run([*cmd, "--out", str(ref_dir)], check=True, env=env, capture_output=True)
    proc = subprocess.Popen([*cmd, "--out", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(out.glob("train-*.safetensors")):
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    done = list(out.glob("train-*.safetensors"))
    assert done and not (out / "manifest.json").exists(), "the run was not killed mid-way"
    subprocess.run([*cmd, "--out", str(out)], check=True, env=env, capture_output=True)
    assert {k: v for k, v in _files(out).items() if not k.startswith(".")} == _files(ref_dir)


def test_shard_i_of_n_and_workers_give_the_same_dataset(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    generate(cfg, tmp_path / "one", "train", 9, 8, progress=False)
    r0 = generate(cfg, tmp_path / "split", "train", 9, 8, shard=(0, 2), progress=False)
    assert not r0["complete"] and not (tmp_path / "split" / "manifest.json").exists()
    with pytest.raises(DatasetError, match="no manifest.json"):
        load_dataset(tmp_path / "split")
    r1 = generate(cfg, tmp_path / "split", "train", 9, 8, shard=(1, 2), progress=False)
    assert r1["complete"]
    generate(cfg, tmp_path / "par", "train", 9, 8, workers=2, progress=False)
    assert _files(tmp_path / "one") == _files(tmp_path / "split") == _files(tmp_path / "par")


def test_val_split_has_the_papers_composition(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plan = val_plan(0)
    assert len(plan) == VAL_WINDOWS == 414
    c = Counter((r.caller, r.competing) for r in plan)
    assert c[("female", True)] + c[("female", False)] == 160
    assert c[("male", True)] + c[("male", False)] == 136
    assert c[("female", True)] + c[("male", True)] == 112
    assert c[(None, False)] == 118 and sum(c.values()) == 414
    assert val_plan(0) == plan and val_plan(1) != plan  # seeded order, same composition
    # generated val windows carry their recipe (one shard of 3 of the 138)
    get_library(cfg.library, "val")
    r = generate(cfg, tmp_path / "val", "val", 0, None, shard=(5, 138), progress=False)
    assert r["windows"] == 414 and r["shards"] == 138 and r["made"] == 1 and not r["complete"]
    (f,) = (tmp_path / "val").glob("val-*.safetensors")
    arrays, meta = read_shard(f)
    assert meta["split"] == "val" and meta["shard"] == "5"
    for j, i in enumerate(range(15, 18)):
        rec = plan[i]
        assert arrays["has_caller"][j] == (rec.caller is not None)
        assert arrays["caller_voice"][j] == {None: L.VOICE_NONE, "female": L.VOICE_FEMALE, "male": L.VOICE_MALE}[rec.caller]
        assert arrays["has_competing"][j] == rec.competing
        assert arrays["source_mask"][j] == (rec.caller is not None)
        if rec.caller is None:
            assert np.abs(arrays["target"][j]).max() < 0.3  # the expert stays put
    with pytest.raises(DatasetError, match="exactly the paper's 414"):
        generate(cfg, tmp_path / "bad", "val", 0, 100, progress=False)


def test_layout_version_mismatch_is_a_clear_error(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "v"
    generate(cfg, out, "train", 2, 3, progress=False)
    m = json.loads((out / "manifest.json").read_text())
    m["layout_version"] = "ad-windows-0"
    (out / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(L.LayoutError, match="'ad-windows-0' does not match this code's 'ad-windows-2'"):
        load_dataset(out)
