"""ODAS link configs load from TOML and reach the compiled core."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from acousticdiffusion.odas import ListenerSettings, OdasConfig, OdasLink, default_captures_dir, read_capture
from acousticdiffusion.tomlconfig import ConfigError


def test_toml_round_trip(tmp_path: Path) -> None:
    f = tmp_path / "robot.toml"
    f.write_text(
        "[odas]\nhop_size = 128\nsample_rate = 16000.0\narray_translation = [0.1, 0.0, 0.5]\n"
        "array_yaw = 0.0\nnear_vertical_elevation = 1.0\n\n"
        '[odas_listener]\nhost = "127.0.0.1"\nssl_port = 0\nsst_port = 0\nseparated_port = -1\npostfiltered_port = -1\n'
    )
    cfg = OdasConfig.from_toml(f)
    assert cfg.array_translation == (0.1, 0.0, 0.5) and cfg.array_yaw == 0.0
    assert cfg.near_vertical_elevation == 1.0 and cfg.min_activity == OdasConfig().min_activity
    settings = ListenerSettings.from_toml(f)
    with OdasLink(settings, cfg) as link:
        ports = link.ports()
        assert ports["ssl"] and ports["sst"] and ports["separated"] is None and ports["postfiltered"] is None
        assert {s.stream: s.port for s in link.status()}["separated"] == 0
    # The identity yaw reaches the core: array-frame bearings come back unchanged.
    sst = read_capture(default_captures_dir() / "caller_only", cfg).sst
    assert sst is not None
    occ = sst.id != 0
    assert abs(math.degrees(float(sst.azimuth[occ].mean())) - 64.0) < 2.0  # README: median 64 deg


def test_toml_errors_name_the_key(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text("[odas]\nhop = 128\n")
    with pytest.raises(ConfigError, match="'hop'"):
        OdasConfig.from_toml(f)
    f.write_text('[odas]\nsample_rate = "fast"\n')
    with pytest.raises(ConfigError, match="sample_rate"):
        OdasConfig.from_toml(f)
