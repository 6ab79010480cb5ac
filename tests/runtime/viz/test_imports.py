"""With ``--foxglove`` / ``--mcap`` off, nothing of the Foxglove SDK or mcap is imported (the robot's
base install does not have them); with ``--mcap`` on, the SDK is what records."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from viz_helpers import ShortRun

CODE = """
import sys
from acousticdiffusion import cli
from acousticdiffusion.runtime.service import RuntimeService
from acousticdiffusion.runtime import run_cli, replay_cli
cli.build_parser("run")
cli.build_parser("replay")
assert cli.main(["replay", {run!r}, "--out", {out!r}, *{extra!r}]) == 0
print("IMPORTED", sorted(m for m in sys.modules if m.split(".")[0] in ("foxglove", "mcap") or m.startswith("acousticdiffusion.runtime.viz.sink")))
"""


def _replay(run: ShortRun, out: Path, extra: list[str]) -> str:
    code = CODE.format(run=str(run.folder), out=str(out), extra=extra)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return next(line for line in res.stdout.splitlines() if line.startswith("IMPORTED"))


def test_the_runtime_without_foxglove_flags_imports_no_foxglove_or_mcap(short_run: ShortRun, tmp_path: Path) -> None:
    assert _replay(short_run, tmp_path / "off", []) == "IMPORTED []"
    on = _replay(short_run, tmp_path / "on", ["--mcap"])
    assert "'foxglove'" in on and "acousticdiffusion.runtime.viz.sink" in on
    assert (tmp_path / "on" / "run.mcap").is_file()
