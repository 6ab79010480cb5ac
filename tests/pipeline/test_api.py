"""The README's "Python API (training)" example, run exactly as it is written (a tiny run)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_block(heading: str) -> str:
    """The first ```python block after ``heading`` in the README."""
    text = README.read_text()
    start = text.index(heading)
    match = re.search(r"```python\n(.*?)```", text[start:], re.S)
    assert match is not None, f"no python block after {heading!r}"
    return match.group(1)


def test_python_api_example_runs_as_written(tmp_path: Path) -> None:
    code = readme_block("## Python API (training)")
    script = tmp_path / "example.py"
    script.write_text(code)
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=1200,
                          env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    for folder in ("runs/api/train", "runs/api/val", "runs/api/model"):
        assert (tmp_path / folder).is_dir(), folder
    assert (tmp_path / "runs/api/val/manifest.json").is_file()
    assert (tmp_path / "runs/api/model/denoiser.onnx").is_file()
    assert (tmp_path / "runs/api/model/onestep.onnx").is_file() and (tmp_path / "runs/api/distill/checkpoints/latest").is_file()
    lines = [ln.split() for ln in proc.stdout.splitlines() if ln.strip()]
    assert [ln[0] for ln in lines] == ["runs/api/model", "policy"], proc.stdout
    for _name, err, within in lines:
        assert 0.0 <= float(err) <= 180.0 and 0.0 <= float(within) <= 100.0
    # the shipped model, trained on 24 000 windows, beats 20 steps of training on 64
    assert float(lines[1][1]) < float(lines[0][1])
