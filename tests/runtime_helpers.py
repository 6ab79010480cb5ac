"""Test helpers for running the runtime as a process."""

from __future__ import annotations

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
