#!/usr/bin/env bash
# All tests: Rust (cargo nextest, or cargo test where nextest is missing), the import contracts
# (lint-imports) and Python (pytest).
# Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
export HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
# The binding crate links libpython only as an extension module; its behaviour is tested from pytest.
if cargo nextest --version >/dev/null 2>&1; then
    cargo nextest run --workspace --exclude acousticdiffusion-python --release --no-fail-fast
else
    cargo test --workspace --exclude acousticdiffusion-python --release
fi
cargo test --workspace --exclude acousticdiffusion-python --release --doc
# Import contracts (pyproject.toml [tool.importlinter]): layers only point down, torch only where allowed.
lint-imports --no-cache
python -m pytest "$@"
