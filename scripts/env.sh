#!/usr/bin/env bash
# Create or reuse the project's virtual environment (.venv), install the Python dependencies
# (base + train + viz + dev extras) and build the Rust extension into it.
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run again (fast when caches are warm).
set -euo pipefail
AD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$AD_ROOT"
export UV_LINK_MODE="${UV_LINK_MODE:-hardlink}"   # link from uv's cache instead of copying GBs of torch
if ! command -v uv >/dev/null 2>&1; then
    echo "[env] installing uv (python3 -m pip install --user uv)" >&2
    python3 -m pip install --quiet --user uv
    export PATH="$HOME/.local/bin:$PATH"
fi
if [ ! -x .venv/bin/python ]; then
    echo "[env] creating .venv" >&2
    uv venv --quiet --python "${AD_PYTHON:-3.11}" .venv
fi
export VIRTUAL_ENV="$AD_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
echo "[env] installing Python dependencies (uv)" >&2
uv pip install --quiet -r pyproject.toml --extra train --extra viz --extra dev
echo "[env] building the Rust extension (maturin develop --release)" >&2
maturin develop --release --uv --quiet >&2
