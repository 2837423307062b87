#!/usr/bin/env bash
# Configures and builds wood3d into ./build (or $WOOD3D_BUILD_DIR). Two jobs:
# the reference machine has two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${WOOD3D_BUILD_DIR:-build}
# ccache (~/.cache/ccache) makes a fresh clone's build cost what changed; the
# base directory and not hashing the working directory (which -g would
# otherwise put in every object's key) let clones in other folders share it.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$build" "${launcher[@]}" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWOOD3D_WERROR=ON "$@" >/dev/null
cmake --build "$build" -j2
