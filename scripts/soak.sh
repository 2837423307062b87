#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The 2000-section soak of docs/reliability.md (tests/daemon/soak.sh): builds
# as scripts/build.sh does, then runs it; samples and the daemon's log stay
# in build/soak/. About half an hour on the two-core reference machine.
# Usage: scripts/soak.sh [SECTIONS] [KILL_EVERY] [LONG_RUN]   (2000 300 800)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build=${WOOD3D_BUILD_DIR:-build}
rm -rf "$build/soak"
WOOD3D_SOAK_OUT=$build/soak WOOD3D_LOG=warning bash tests/daemon/soak.sh "$build/daemon/wood3dd" config/sim.toml \
  tests/daemon/check_session.py "${1:-2000}" "${2:-300}" "${3:-800}"
