"""SIGTERM / SIGINT from the first line of ``acousticdiffusion run`` (issue 16): during start-up
(sockets bound, models loading) they stop it cleanly with a message and exit code 0, no traceback,
every socket released."""

from __future__ import annotations

import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from runtime_helpers import EPHEMERAL_PORTS


# The models load until the test signals (a stand-in that waits in Python, so the signal lands
# during loading whatever the machine's speed).
HELD_LOAD = """
import sys, time
import acousticdiffusion.runtime.service as service
def held(cfg):
    print("LOADING", file=sys.stderr, flush=True)
    time.sleep(120)
service.load_stage = held
from acousticdiffusion import cli
sys.exit(cli.main(sys.argv[1:]))
"""


class _Lines(threading.Thread):
    def __init__(self, stream) -> None:  # type: ignore[no-untyped-def]
        super().__init__(daemon=True)
        self.stream, self.q, self.all = stream, queue.Queue(), []  # type: ignore[var-annotated]
        self.start()

    def run(self) -> None:
        for line in self.stream:
            self.all.append(line)
            self.q.put(line)

    def wait_for(self, text: str, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                if text in self.q.get(timeout=max(0.0, deadline - time.monotonic())):
                    return
            except queue.Empty:
                raise AssertionError(f"{text!r} never came: {''.join(self.all)[-2000:]}") from None


def _start(args: list[str], tmp: Path) -> tuple[subprocess.Popen, _Lines]:  # type: ignore[type-arg]
    cfg = tmp / "robot.toml"
    cfg.write_text(EPHEMERAL_PORTS)
    p = subprocess.Popen([sys.executable, *args, "run", "--config", str(cfg), "--run-dir", str(tmp / "run")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    return p, _Lines(p.stderr)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_the_models_load_stops_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    p, err = _start(["-c", HELD_LOAD], tmp_path)
    err.wait_for("LOADING")
    t0 = time.monotonic()
    p.send_signal(sig)
    p.wait(timeout=30)
    err.join(timeout=10)
    text = "".join(err.all)
    assert p.returncode == 0, text[-3000:]
    assert f"{sig.name} while binding the ports and loading the models: stopped before the runtime ran" in text
    assert "Traceback" not in text
    assert time.monotonic() - t0 < 20
    assert not (tmp_path / "run").exists()  # nothing half-written


def test_sigterm_right_after_loading_starts_stops_cleanly(tmp_path: Path) -> None:
    """The real models: whether the signal lands while they load or just after, the exit is clean."""
    p, err = _start(["-m", "acousticdiffusion.cli"], tmp_path)
    err.wait_for("loading the recognizer and the policy")
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=60)
    err.join(timeout=10)
    text = "".join(err.all)
    assert p.returncode == 0, text[-3000:]
    assert "Traceback" not in text
    assert "SIGTERM while binding the ports and loading the models" in text or "stopped by SIGTERM" in text, text[-2000:]


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_a_failed_start_releases_its_ports_at_once(tmp_path: Path) -> None:
    """In process: a start that fails after binding (here: no policy model) closes what it opened."""
    from acousticdiffusion.odas.link_config import ListenerSettings
    from acousticdiffusion.runtime.config import LoopConfig, OdometryConfig, RuntimeConfig
    from acousticdiffusion.runtime.service import RuntimeService

    odom, sst = _free_port(), _free_port()
    cfg = RuntimeConfig(runtime=LoopConfig(policy=str(tmp_path / "no-such-policy"), log_dir=""),
                        odometry=OdometryConfig(transport="tcp", port=odom),
                        odas_listener=ListenerSettings(ssl_port=0, sst_port=sst, separated_port=0, postfiltered_port=-1))
    with pytest.raises(Exception, match="no-such-policy"):
        RuntimeService(cfg)
    for port in (odom, sst):
        again = socket.socket()
        again.bind(("127.0.0.1", port))
        again.close()
