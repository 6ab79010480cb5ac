"""``--foxglove`` / ``--mcap``: parsing and where the MCAP goes."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from acousticdiffusion.runtime.viz import options


def parse(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    options.add_arguments(p, "the output folder")
    return p.parse_args(list(argv))


def test_flags_default_to_off_and_a_bare_flag_takes_the_default() -> None:
    off = parse()
    assert not options.wanted(off) and options.make_sink(off) is None
    on = parse("--foxglove", "--mcap")
    assert on.foxglove == options.DEFAULT_PORT and on.foxglove_host == "127.0.0.1"
    assert options.mcap_path(on, Path("/r")) == Path("/r/run.mcap")
    given = parse("--foxglove", "0", "--mcap", "a.mcap")
    assert given.foxglove == 0 and options.mcap_path(given, None) == Path("a.mcap")


def test_a_bare_mcap_without_a_folder_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="--mcap"):
        options.mcap_path(parse("--mcap"), None)
