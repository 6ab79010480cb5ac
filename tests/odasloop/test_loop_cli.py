"""``odas-loop --foxglove [PORT] --mcap``: what the trial's runtime process is given."""

from __future__ import annotations

import argparse

import pytest
from acousticdiffusion.odasloop.loop_cli import add_arguments, runtime_args


def parse(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(list(argv))


def test_foxglove_and_mcap_reach_the_runtime_command() -> None:
    assert runtime_args(parse()) == ()
    assert runtime_args(parse("--foxglove")) == ("--foxglove", "8765", "--foxglove-host", "127.0.0.1")
    assert runtime_args(parse("--foxglove", "9000", "--mcap")) == ("--foxglove", "9000", "--foxglove-host", "127.0.0.1",
                                                                    "--mcap")


def test_a_port_out_of_range_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="--foxglove 70000"):
        runtime_args(parse("--foxglove", "70000"))
