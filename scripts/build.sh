#!/usr/bin/env bash
# Configures and builds wood3d into ./build (or $WOOD3D_BUILD_DIR). Two jobs:
# the reference machine has two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${WOOD3D_BUILD_DIR:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWOOD3D_WERROR=ON "$@" >/dev/null
cmake --build "$build" -j2
