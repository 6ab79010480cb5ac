"""``odas-loop --foxglove [PORT] --mcap``: what the trial's runtime process is given."""

from __future__ import annotations

import argparse

import pytest
from acousticdiffusion.odasloop.array import ENERGY_MU
from acousticdiffusion.odasloop.loop_cli import add_arguments, runtime_args, trial_settings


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


def test_odas_energy_reaches_the_trial_and_a_bad_pair_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert trial_settings(parse(), "runtime", 1, ()).odas_energy_mu == ENERGY_MU
    got = trial_settings(parse("--odas-energy", "0.2,0.08"), "odas-goal", 1, ())
    assert got.odas_energy_mu == (0.2, 0.08) and got.controller == "odas-goal" and got.seed == 1
    for bad in ("0.08,0.2", "0.2", "a,b"):
        with pytest.raises(SystemExit):
            parse("--odas-energy", bad)
        assert "--odas-energy" in capsys.readouterr().err


def test_array_side_reaches_renderer_and_profile_and_a_bad_side_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    from acousticdiffusion.odasloop.array import ArrayGeometry, OdasProfile

    assert trial_settings(parse(), "runtime", 0, ()).geometry == ArrayGeometry()
    got = trial_settings(parse("--array-side", "0.2"), "runtime", 0, ())
    assert got.geometry.side_m == 0.2
    # one geometry serves the room renderer and odaslive's profile: the mics the profile lists are these
    radius = float(got.geometry.mics[0, 0])
    assert radius == pytest.approx(0.2 / 2 ** 0.5)
    assert f"mu = ({radius:+.5f}, +0.00000, +0.00000)" in OdasProfile(1, 2, 3, 4, geometry=got.geometry).text()
    for bad in ("0", "2", "wide"):
        with pytest.raises(SystemExit):
            parse("--array-side", bad)
        assert "--array-side" in capsys.readouterr().err


def test_odas_probation_reaches_the_trial_and_a_bad_pair_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    from acousticdiffusion.odasloop.array import PROBATION

    assert trial_settings(parse(), "runtime", 0, ()).odas_probation == PROBATION
    assert trial_settings(parse("--odas-probation", "40,0.6"), "runtime", 0, ()).odas_probation == (40, 0.6)
    for bad in ("0,0.8", "40", "40,1.5", "x,0.8"):
        with pytest.raises(SystemExit):
            parse("--odas-probation", bad)
        assert "--odas-probation" in capsys.readouterr().err
