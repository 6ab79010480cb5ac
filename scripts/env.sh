#!/usr/bin/env bash
# Create or reuse the project's virtual environment (.venv), install the Python dependencies
# (base + train + viz + odasloop + dev extras) and build the Rust extension into it.
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run again (fast when caches are warm).
set -euo pipefail
AD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$AD_ROOT"
export UV_LINK_MODE="${UV_LINK_MODE:-hardlink}"   # link from uv's cache instead of copying GBs of torch
# Another virtual environment may be active (a clone beside a checkout): leave it, so that uv is
# bootstrapped with the system's python3 (a uv-made venv has no pip) and nothing lands in it.
if [ -n "${VIRTUAL_ENV:-}" ] && [ "$VIRTUAL_ENV" != "$AD_ROOT/.venv" ]; then
    echo "[env] leaving the active virtual environment $VIRTUAL_ENV" >&2
    PATH="$(printf '%s' "$PATH" | tr ':' '\n' | grep -vxF "$VIRTUAL_ENV/bin" | paste -sd: -)"
    unset VIRTUAL_ENV PYTHONHOME
fi
case ":$PATH:" in *":$HOME/.local/bin:"*) ;; *) [ -x "$HOME/.local/bin/uv" ] && PATH="$HOME/.local/bin:$PATH" ;; esac
export PATH
if ! command -v uv >/dev/null 2>&1; then
    echo "[env] installing uv (python3 -m pip install --user uv)" >&2
    python3 -m pip install --quiet --user uv
    export PATH="$HOME/.local/bin:$PATH"
    if ! command -v uv >/dev/null 2>&1; then  # e.g. pip's record of uv without its binary
        echo "[env] uv is still not on PATH after 'python3 -m pip install --user uv'; install it" \
             "(python3 -m pip install --user --force-reinstall uv) and run again" >&2
        exit 1
    fi
fi
if [ ! -x .venv/bin/python ]; then
    echo "[env] creating .venv" >&2
    uv venv --quiet --python "${AD_PYTHON:-3.11}" .venv
fi
export VIRTUAL_ENV="$AD_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
if ! command -v espeak-ng >/dev/null 2>&1 || ! command -v sox >/dev/null 2>&1; then
    # the recognizer's synthesized fitting/test set speaks with espeak-ng (Debian packages)
    echo "[env] installing espeak-ng and sox (apt-get)" >&2
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    ($SUDO apt-get update -qq && $SUDO apt-get install -y -qq espeak-ng sox) >&2 \
        || echo "[env] could not install espeak-ng/sox: synthesized-speech tests will be skipped" >&2
fi
echo "[env] installing Python dependencies (uv)" >&2
uv pip install --quiet -r pyproject.toml --extra train --extra viz --extra odasloop --extra dev
echo "[env] building the Rust extension (maturin develop --release)" >&2
maturin develop --release --uv --quiet >&2
