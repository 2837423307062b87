#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=${WOOD3D_BUILD_DIR:-build}
ctest --test-dir "$build" -j2 --output-on-failure --timeout 600
