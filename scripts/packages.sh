#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# Both Debian packages from a clone: wood3d_<version>_amd64.deb from the
# native build (build/) and wood3d_<version>_arm64.deb from the cross build
# (build-arm64/, scripts/cross-arm64.sh: sysroot cached in
# ~/.cache/wood3d-arm64), each by scripts/package.sh, lintian included.
#
#   bash scripts/packages.sh [OUT]      (default: packages/)
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(realpath -m "${1:-packages}")
bash scripts/install-deps.sh
bash scripts/build.sh
bash scripts/package.sh --build-dir build --out "$out"
bash scripts/cross-arm64.sh --no-test
bash scripts/package.sh --build-dir "${WOOD3D_ARM64_BUILD_DIR:-build-arm64}" --arch arm64 \
  --sysroot "${WOOD3D_ARM64_CACHE:-$HOME/.cache/wood3d-arm64}/sysroot" --out "$out"
ls -l "$out"/wood3d_*.deb
