"""The wheel as a user meets it: built with maturin, installed into a fresh virtual environment
without torch, run from a directory that is not a checkout.

Checks that the shipped models and configs are found as package data, that ``replay`` of a real ODAS
capture and ``run`` (holding with its reason when nothing is connected) work, that torch and
transformers are never imported (not even tried), and that nothing is written inside the installed
package. The same wheel (abi3) is also installed for Python 3.10, the interpreter of JetPack 6.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.resources import source_checkout
from runtime_helpers import EPHEMERAL_PORTS

REPO = source_checkout()
FORBIDDEN = ("torch", "transformers")

# Installed with PYTHONPATH into the test's interpreter only (outside the package): records every
# attempt to import a forbidden module, whether or not the import would succeed.
AUDIT = '''
import atexit, json, os, sys
_tried = set()
class _Audit:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {forbidden!r}:
            _tried.add(name)
        return None
sys.meta_path.insert(0, _Audit())
@atexit.register
def _dump():
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in {forbidden!r})
    with open(os.environ["AD_IMPORT_AUDIT"], "a") as fh:
        fh.write(json.dumps({{"argv": sys.argv, "tried": sorted(_tried), "loaded": loaded}}) + "\\n")
'''.format(forbidden=FORBIDDEN)



def _uv() -> str:
    uv = shutil.which("uv") or str(Path.home() / ".local" / "bin" / "uv")
    if not Path(uv).exists():
        pytest.fail("uv is needed to make the fresh environment (scripts/env.sh installs it)")
    return uv


def _python310() -> str | None:
    """A working CPython 3.10: $AD_PYTHON310, else python3.10 on PATH or under pyenv."""
    candidates = [os.environ.get("AD_PYTHON310"), shutil.which("python3.10"), "/usr/bin/python3.10",
                  *sorted(glob.glob(str(Path.home() / ".pyenv" / "versions" / "3.10*" / "bin" / "python3.10")))]
    for c in candidates:
        if not c:
            continue
        try:
            out = subprocess.run([c, "-c", "import sys; print(sys.version_info[:2] == (3, 10))"],
                                 capture_output=True, text=True, timeout=30)
        except OSError:
            continue
        if out.returncode == 0 and out.stdout.strip() == "True":
            return c
    return None


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    assert REPO is not None, "the packaging test runs from a source checkout"
    out = tmp_path_factory.mktemp("wheels")
    maturin = shutil.which("maturin") or str(Path(sys.executable).with_name("maturin"))
    proc = subprocess.run([maturin, "build", "--release", "--quiet", "-o", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (whl,) = out.glob("acousticdiffusion-*.whl")
    return whl


def _install(wheel: Path, root: Path, python: str) -> tuple[Path, Path]:
    """A fresh venv under ``root`` with the wheel (base install, byte-compiled as pip does); returns
    (its python, the installed package folder)."""
    venv = root / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    subprocess.run([_uv(), "venv", "--quiet", "--python", python, str(venv)], check=True, env=env, timeout=300)
    py = venv / "bin" / "python"
    proc = subprocess.run([_uv(), "pip", "install", "--quiet", "--compile-bytecode", "--python", str(py), str(wheel)],
                          capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    pkg = Path(subprocess.run([str(py), "-c", "import acousticdiffusion, os; print(os.path.dirname(acousticdiffusion.__file__))"],
                              capture_output=True, text=True, check=True, env=env, cwd=root).stdout.strip())
    return py, pkg


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def _cli(py: Path, args: list[str], cwd: Path, audit: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    hook = audit.parent / "audit_hook"
    hook.mkdir(exist_ok=True)
    (hook / "sitecustomize.py").write_text(AUDIT)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env.update(PYTHONPATH=str(hook), AD_IMPORT_AUDIT=str(audit), AD_ODAS_CAPTURES=str(default_captures_dir()),
               HF_HUB_OFFLINE="1")
    exe = py.with_name("acousticdiffusion")
    return subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=timeout)


def _assert_torch_free(audit: Path, runs: int) -> None:
    records = [json.loads(line) for line in audit.read_text().splitlines()]
    assert len(records) == runs, records
    for r in records:
        assert r["tried"] == [] and r["loaded"] == [], r


def test_wheel_ships_models_and_configs_but_no_training_artefacts(wheel: Path) -> None:
    import zipfile

    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("acousticdiffusion/models/policy/denoiser.onnx", "acousticdiffusion/models/policy/policy.json",
                   "acousticdiffusion/models/policy-eps/encoder.onnx",
                   "acousticdiffusion/models/recognizer/embedded/meta.json",
                   "acousticdiffusion/configs/robot.toml", "acousticdiffusion/configs/synth.toml",
                   "acousticdiffusion/runtime/viz/layout.json"):
        assert needed in names, needed
    data = [n for n in names if "/models/" in n]
    assert all(n.endswith((".onnx", ".safetensors", ".json", "LICENSE", "README.md")) for n in data), data
    assert wheel.stat().st_size < 40e6, f"wheel is {wheel.stat().st_size / 1e6:.1f} MB"


def test_fresh_venv_without_torch_replays_a_capture_and_runs_from_any_directory(wheel: Path, tmp_path: Path) -> None:
    py, pkg = _install(wheel, tmp_path, sys.executable)
    before = _snapshot(pkg)
    work = tmp_path / "work"
    work.mkdir()
    audit = tmp_path / "imports.jsonl"

    no_torch = subprocess.run([str(py), "-c", "import importlib.util as u; print(u.find_spec('torch') is None)"],
                              capture_output=True, text=True, check=True)
    assert no_torch.stdout.strip() == "True", "the fresh environment must not have torch"

    rep = _cli(py, ["replay", "caller_only", "--out", "replay"], work, audit)
    assert rep.returncode == 0, rep.stderr[-3000:]
    summary = json.loads((work / "replay" / "summary.json").read_text())
    assert summary["plans"] > 0 and summary["within_30deg"] > 0.5, summary
    assert (work / "replay" / "plans.jsonl").is_file()
    assert "matplotlib is not installed" in rep.stderr  # the base install has no plotting: said, not failed

    (work / "robot.toml").write_text(EPHEMERAL_PORTS)
    run = _cli(py, ["run", "--config", "robot.toml", "--duration", "2"], work, audit)
    assert run.returncode == 0, run.stderr[-3000:]
    (run_dir,) = (work / "runs" / "runtime").iterdir()  # the default log_dir, under the current directory
    holds = [json.loads(line) for line in (run_dir / "plans.jsonl").read_text().splitlines()]
    assert holds and all(h["type"] == "hold" and h["reason"] == "waiting for ODAS" for h in holds), holds[:3]

    cfg = _cli(py, ["config", "robot", "--out", "copy.toml"], work, audit)
    assert cfg.returncode == 0 and (work / "copy.toml").read_text() == (pkg / "configs" / "robot.toml").read_text()

    # the Foxglove view is the viz extra: without it, --foxglove is a clear refusal, not a crash
    fox = _cli(py, ["run", "--config", "robot.toml", "--duration", "1", "--foxglove", "0"], work, audit)
    assert fox.returncode == 2 and "pip install 'acousticdiffusion[viz]'" in fox.stderr, fox.stderr[-2000:]

    _assert_torch_free(audit, runs=4)
    assert _snapshot(pkg) == before, "something was written inside the installed package"


def test_the_same_wheel_runs_on_python_310(wheel: Path, tmp_path: Path) -> None:
    py310 = _python310()
    if py310 is None:
        pytest.skip("no CPython 3.10 on this machine (set AD_PYTHON310)")
    py, pkg = _install(wheel, tmp_path, py310)
    before = _snapshot(pkg)
    work = tmp_path / "work"
    work.mkdir()
    audit = tmp_path / "imports.jsonl"
    (work / "robot.toml").write_text(EPHEMERAL_PORTS)  # read through the tomli fallback
    run = _cli(py, ["run", "--config", "robot.toml", "--duration", "1"], work, audit)
    assert run.returncode == 0, run.stderr[-3000:]
    rep = _cli(py, ["replay", "caller_only", "--out", "replay"], work, audit)
    assert rep.returncode == 0, rep.stderr[-3000:]
    assert json.loads((work / "replay" / "summary.json").read_text())["plans"] > 0
    _assert_torch_free(audit, runs=2)
    assert _snapshot(pkg) == before
