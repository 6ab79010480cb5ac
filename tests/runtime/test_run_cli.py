"""``acousticdiffusion run`` as a process: starts, holds while nothing arrives, stops on SIGTERM with
its latency summary; refuses a config it cannot honour with a clear message."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from runtime_helpers import EPHEMERAL_PORTS


def _run(args: list[str], **kw) -> subprocess.Popen:  # type: ignore[no-untyped-def]
    return subprocess.Popen([sys.executable, "-m", "acousticdiffusion.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.parametrize("viz", [[], ["--foxglove", "0", "--mcap"]], ids=["plain", "foxglove"])
def test_run_holds_without_inputs_and_stops_cleanly_on_sigterm(tmp_path: Path, viz: list[str]) -> None:
    cfg = tmp_path / "robot.toml"
    cfg.write_text(EPHEMERAL_PORTS)
    run_dir = tmp_path / "run"
    p = _run(["run", "--config", str(cfg), "--run-dir", str(run_dir), *viz])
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
    if viz:  # the live view was served and the run recorded next to its run log, finished on SIGTERM
        assert "Foxglove: open a Foxglove WebSocket connection to ws://127.0.0.1:" in err
        from mcap.reader import make_reader

        with (run_dir / "run.mcap").open("rb") as fh:
            reader = make_reader(fh)
            topics = {ch.topic for _, ch, _ in reader.iter_messages()}
            assert reader.get_summary() is not None
        assert {"/plan/path", "/runtime/plan", "/runtime/log"} <= topics


def test_run_refuses_a_foxglove_port_in_use(tmp_path: Path) -> None:
    import socket

    cfg = tmp_path / "robot.toml"
    cfg.write_text(EPHEMERAL_PORTS)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        p = _run(["run", "--config", str(cfg), "--run-dir", str(tmp_path / "r"), "--foxglove", str(busy.getsockname()[1])])
        _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "--foxglove" in err and "cannot serve" in err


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
