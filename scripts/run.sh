#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the main job on the bundled
# default: a simulated doorway scan (deterministic, seed 1) through every pipeline stage.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${HIDA_BUILD_DIR:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)" --target hida hidad hidactl
exec bash scripts/demo.sh "$build" "${1:-out/demo}"
