"""A policy that declares the occupancy channel reads it as a 7th BEV channel; blind ones never see it."""

from __future__ import annotations

import numpy as np
import pytest
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows import layout as L


def _windows(n: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {k: rng.random((n, *s)).astype(d) for k, (s, d) in L.ARRAYS.items() if k in L.INPUT_ARRAYS}


def test_the_occupancy_channel_is_appended_only_for_a_policy_that_reads_it() -> None:
    w = _windows()
    blind = policy_inputs(w)
    seeing = policy_inputs(w, occupancy=True)
    assert blind["bev"].shape == (3, 6, 64, 64) and seeing["bev"].shape == (3, 7, 64, 64)
    assert np.array_equal(seeing["bev"][:, :6], blind["bev"]) and np.array_equal(seeing["bev"][:, 6], w["occupancy"])
    old = {k: v for k, v in w.items() if k != "occupancy"}  # layout-1 windows
    assert policy_inputs(old)["bev"].shape == (3, 6, 64, 64)
    with pytest.raises(ValueError, match="occupancy"):
        policy_inputs(old, occupancy=True)


def test_the_config_ties_the_channel_count_to_the_flag() -> None:
    assert PolicyConfig(occupancy=True, bev_channels=7).occupancy
    with pytest.raises(ConfigError, match="bev_channels"):
        PolicyConfig(occupancy=True)
    with pytest.raises(ConfigError, match="bev_channels"):
        PolicyConfig(bev_channels=7)
    old = PolicyConfig().to_dict()
    old.pop("occupancy")  # a policy.json written before the flag existed
    assert PolicyConfig.from_dict(old).occupancy is False
