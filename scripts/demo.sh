#!/usr/bin/env bash
# The main job: the end-to-end demo on the embedded defaults. Extra arguments go to
# `acousticdiffusion demo` (see `acousticdiffusion demo --help`).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
exec acousticdiffusion demo "$@"
