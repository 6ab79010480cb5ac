"""``acousticdiffusion run`` as a process: starts, holds while nothing arrives, stops on SIGTERM with
its latency summary; refuses a config it cannot honour with a clear message."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from runtime_helpers import EPHEMERAL_PORTS


def _run(args: list[str], **kw) -> subprocess.Popen:  # type: ignore[no-untyped-def]
    return subprocess.Popen([sys.executable, "-m", "acousticdiffusion.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_run_holds_without_inputs_and_stops_cleanly_on_sigterm(tmp_path: Path) -> None:
    cfg = tmp_path / "robot.toml"
    cfg.write_text(EPHEMERAL_PORTS)
    run_dir = tmp_path / "run"
    p = _run(["run", "--config", str(cfg), "--run-dir", str(run_dir)])
    deadline = time.monotonic() + 60
    while not (run_dir / "plans.jsonl").exists() or "waiting for ODAS" not in (run_dir / "plans.jsonl").read_text():
        assert p.poll() is None, p.stderr.read() if p.stderr else ""
        assert time.monotonic() < deadline, "no hold logged"
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err[-2000:]
    summary = json.loads(out)
    assert summary["plans"] >= 1 and summary["errors"] == 0
    hold = json.loads((run_dir / "plans.jsonl").read_text().splitlines()[0])
    assert hold["type"] == "hold" and hold["path"] == [] and hold["reason"] == "waiting for ODAS"
    assert (run_dir / "latency.json").exists() and json.loads((run_dir / "meta.json").read_text())["recognizer_backend"]


def test_run_refuses_ros2_without_rclpy_and_bad_configs(tmp_path: Path) -> None:
    cfg = tmp_path / "robot.toml"
    cfg.write_text(EPHEMERAL_PORTS.replace("[publish]\nport = 9", '[publish]\ntransport = "ros2"'))
    p = _run(["run", "--config", str(cfg), "--run-dir", str(tmp_path / "r")])
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "rclpy is not importable" in err
    cfg.write_text("[runtime]\nodom_stale_s = -1\n")
    p = _run(["run", "--config", str(cfg)])
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "odom_stale_s" in err
