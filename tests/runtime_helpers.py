"""Test helpers for the runtime: a config whose every socket is ephemeral (for running it as a
process), and comparing its inputs."""

from __future__ import annotations

import dataclasses

import numpy as np

EPHEMERAL = {"odometry": {"port": "0"}, "publish": {"port": "9"},
             "odas_listener": {"ssl_port": "0", "sst_port": "0", "separated_port": "0", "postfiltered_port": "-1"}}
"""TOML values per table: odometry and ODAS on free ports, paths to the discard port."""


def runtime_toml(overrides: dict[str, dict[str, str]] | None = None) -> str:
    """The ephemeral config as TOML text, with ``overrides`` (table -> key -> TOML value) applied."""
    tables = {k: dict(v) for k, v in EPHEMERAL.items()}
    for table, kv in (overrides or {}).items():
        tables.setdefault(table, {}).update(kv)
    return "".join(f"[{t}]\n" + "".join(f"{k} = {v}\n" for k, v in kv.items()) for t, kv in tables.items())


EPHEMERAL_PORTS = runtime_toml()
"""The ephemeral config as TOML text."""


def assert_same_obs(a: object, b: object) -> None:
    """Two observations (dataclasses of scalars and arrays) are equal field by field, dtypes included
    (fields that take no part in equality, like ``received``, are skipped)."""
    assert type(a) is type(b)
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        if not f.compare:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and np.array_equal(va, vb, equal_nan=True), f.name
        else:
            assert va == vb, f.name
