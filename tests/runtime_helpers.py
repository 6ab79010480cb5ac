"""Test helpers for the runtime: a config for running it as a process, and comparing its inputs."""

from __future__ import annotations

import numpy as np

# A runtime config that binds only ephemeral ports (several test runs may share a machine): ODAS
# sinks and odometry on port 0, paths to the discard port, the postfiltered stream off.
EPHEMERAL_PORTS = """
[odometry]
port = 0
[publish]
port = 9
[odas_listener]
ssl_port = 0
sst_port = 0
separated_port = 0
postfiltered_port = -1
"""


def assert_same_obs(a: object, b: object) -> None:
    """Two observations (dataclasses of scalars and arrays) are equal field by field, dtypes included."""
    assert type(a) is type(b)
    for f in a.__dataclass_fields__:  # type: ignore[attr-defined]
        va, vb = getattr(a, f), getattr(b, f)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and np.array_equal(va, vb, equal_nan=True), f
        else:
            assert va == vb, f
