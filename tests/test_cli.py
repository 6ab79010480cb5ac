"""The command line: every command parses its --help, and the top level stays light."""

from __future__ import annotations

import subprocess
import sys

import pytest

from acousticdiffusion import cli


def test_top_level_help_lists_commands_without_importing_torch() -> None:
    code = ("import sys; from acousticdiffusion import cli\n"
            "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('torch' in sys.modules, 'transformers' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    for name in cli.COMMANDS:
        assert name in out
    assert out.strip().endswith("False False")


@pytest.mark.parametrize("command", sorted(cli.COMMANDS))
def test_every_command_has_working_help(command: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    assert "usage: acousticdiffusion " + command in capsys.readouterr().out


def test_unknown_command_is_an_error(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["fly"])
    assert exc.value.code == 2
    assert "invalid choice: 'fly'" in capsys.readouterr().err


def test_every_bench_target_has_working_help() -> None:
    from acousticdiffusion.bench.cli import TARGETS, target_parser

    for name in TARGETS:
        parser, module = target_parser(name)
        assert callable(getattr(module, "run"))
        assert "--json" in parser.format_help()


def test_config_lists_prints_and_copies_the_shipped_configs(tmp_path, capsys) -> None:
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.config import RuntimeConfig

    assert cli.main(["config"]) == 0
    listed = [line.split("\t")[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == ["distill", "field", "policy", "policy-occ", "robot", "synth"]
    assert cli.main(["config", "robot"]) == 0
    assert capsys.readouterr().out == shipped_config("robot").read_text()
    out = tmp_path / "robot.toml"
    assert cli.main(["config", "robot", "--out", str(out)]) == 0
    assert RuntimeConfig.from_toml(out) == RuntimeConfig()  # the copy holds the built-in defaults
    from acousticdiffusion.policy.training.distill import DistillConfig

    assert DistillConfig.from_toml(shipped_config("distill")) == DistillConfig()
    assert cli.main(["config", "robot", "--out", str(out)]) == 2  # never over an existing file
    assert cli.main(["config", "robot", "--out", str(out), "--force"]) == 0
    assert cli.main(["config", "nope"]) == 2
