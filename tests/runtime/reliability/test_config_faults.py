"""Bad configs for ``acousticdiffusion run`` (issue 16, cases 8 and 9): every invalid port, listener
setting, host and transport exits with code 2 and a message naming the key and the value, before
any model is loaded; nothing escapes as a traceback."""

from __future__ import annotations

import logging
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
from acousticdiffusion import cli
from runtime_helpers import runtime_toml


@pytest.fixture(scope="module")
def busy() -> Iterator[tuple[int, int]]:
    """A TCP and a UDP port in use (ephemeral, held by this test)."""
    t = socket.socket()
    t.bind(("127.0.0.1", 0))
    t.listen(1)
    u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    u.bind(("127.0.0.1", 0))
    yield t.getsockname()[1], u.getsockname()[1]
    t.close()
    u.close()


CASES = [
    # (table, key, TOML value, what the message must contain besides the key)
    ("odas_listener", "sst_port", "-5", "-5"),
    ("odas_listener", "sst_port", "70000", "70000"),
    ("odas_listener", "ssl_port", "-1", "-1"),  # the runtime needs both JSON streams
    ("odas_listener", "ssl_port", '"9001"', "'9001'"),
    ("odas_listener", "channels", "0", "0"),
    ("odas_listener", "channels", "100000000000000000000", "100000000000000000000"),
    ("odas_listener", "sample_bits", "7", "7"),
    ("odas_listener", "queue_capacity", "0", "0"),
    ("odas_listener", "join_window", "0", "0"),
    ("odas_listener", "takeover_idle_s", "0.0", "0"),
    ("odas_listener", "host", '"999.1.1.1"', "999.1.1.1"),
    ("odas_listener", "host", '"not a host"', "not a host"),
    ("odas_listener", "separated_port", "12345", "12345"),  # with postfiltered_port = 12345 below
    ("odas", "hop_size", "0", "0"),
    ("odas", "max_message_bytes", "0", "0"),
    ("odas", "sample_rate", "-16000.0", "-16000"),
    ("odas", "max_timestamp_jump_s", "0.0", "0"),
    ("odometry", "port", "-1", "-1"),
    ("odometry", "port", "65536", "65536"),
    ("odometry", "host", '"999.1.1.1"', "999.1.1.1"),
    ("odometry", "host", '"8.8.8.8"', "8.8.8.8"),  # not an address of this machine
    ("odometry", "transport", '"carrier-pigeon"', "carrier-pigeon"),
    ("odometry", "max_line_bytes", "10", "10"),
    ("odometry", "sender_timeout_s", "0.0", "0"),
    ("publish", "port", "70000", "70000"),
    ("publish", "port", "0", "0"),  # UDP paths need the receiver's port
    ("publish", "host", '"999.1.1.1"', "999.1.1.1"),
    ("publish", "transport", '"smoke"', "smoke"),
]


def _run(tmp_path: Path, text: str, caplog: pytest.LogCaptureFixture) -> tuple[int, str]:
    cfg = tmp_path / "robot.toml"
    cfg.write_text(text)
    with caplog.at_level(logging.INFO, logger="acousticdiffusion"):
        rc = cli.main(["run", "--config", str(cfg), "--duration", "0.1", "--run-dir", str(tmp_path / "run")])
    return rc, "\n".join(r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR)


@pytest.mark.parametrize("table,key,value,shown", CASES, ids=[f"{t}.{k}={v}" for t, k, v, _ in CASES])
def test_an_invalid_value_exits_2_naming_key_and_value(tmp_path: Path, caplog: pytest.LogCaptureFixture, table: str,
                                                       key: str, value: str, shown: str) -> None:
    text = runtime_toml({table: {key: value}})
    if key == "separated_port":
        text = text.replace("postfiltered_port = -1", "postfiltered_port = 12345")
    rc, err = _run(tmp_path, text, caplog)
    assert rc == 2, err
    assert f"[{table}]" in err and key in err and shown in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "run").exists()  # refused before anything started


@pytest.mark.parametrize("table,key,transport", [("odas_listener", "sst_port", None), ("odometry", "port", "udp"),
                                                 ("odometry", "port", "tcp"), ("publish", "port", "tcp")])
def test_a_port_in_use_exits_2_naming_it(tmp_path: Path, caplog: pytest.LogCaptureFixture, busy: tuple[int, int],
                                         table: str, key: str, transport: str | None) -> None:
    port = busy[1] if transport == "udp" else busy[0]
    text = runtime_toml({table: {key: str(port)}})
    if transport:
        text = text.replace(f"[{table}]\n", f'[{table}]\ntransport = "{transport}"\n', 1)
    rc, err = _run(tmp_path, text, caplog)
    assert rc == 2, err
    assert f"[{table}]" in err and key in err and str(port) in err and "in use" in err, err
