"""Test helpers for the runtime as a process: a config whose every socket is ephemeral."""

from __future__ import annotations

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
