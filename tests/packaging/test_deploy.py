"""The deployment example of docs/deploy.md: the systemd unit starts a command our CLI accepts."""

from __future__ import annotations

import configparser
import shlex
from pathlib import Path

from acousticdiffusion.cli import build_parser

UNIT = Path(__file__).resolve().parents[2] / "docs" / "examples" / "acousticdiffusion.service"


def test_systemd_unit_runs_the_runtime_with_a_config_our_cli_accepts() -> None:
    unit = configparser.ConfigParser(interpolation=None, strict=True)
    unit.optionxform = str  # systemd keys are case sensitive
    unit.read_string(UNIT.read_text())
    assert set(unit.sections()) == {"Unit", "Service", "Install"}
    for section in unit.sections():
        for key, value in unit[section].items():
            assert "#" not in value, f"{key}: systemd has no inline comments ({value!r})"
    svc = unit["Service"]
    assert svc["KillSignal"] == "SIGTERM" and svc["WorkingDirectory"].startswith("/")
    exe, *argv = shlex.split(svc["ExecStart"])
    assert exe.endswith("/bin/acousticdiffusion") and argv[0] == "run"
    args = build_parser("run").parse_args(argv)
    assert args.command == "run" and str(args.config).startswith("/etc/")
    assert "odas.service" in unit["Unit"]["Before"]  # our listener must be up before ODAS connects
