#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The mesh exports read back by independent readers: every fixture in every
# format (mesh_export_tool fixtures), then check_exports.py with Debian's
# meshio (/usr/bin/python3: the python3 on PATH may be another one without
# it), gmsh and ccx. All three come from scripts/install-deps.sh; a missing
# one is a failure, not a skip.
# Usage: export_readers.sh MESH_EXPORT_TOOL CHECK_EXPORTS_PY
set -euo pipefail
tool=$(realpath "$1")
checker=$(realpath "$2")
py=/usr/bin/python3
gmsh=$(command -v gmsh || true)
ccx=$(command -v ccx || true)
[[ -x $py ]] && $py -c 'import meshio' || { echo "FAIL: $py with meshio is missing (python3-meshio)"; exit 1; }
[[ -n $gmsh ]] || { echo "FAIL: gmsh is missing"; exit 1; }
[[ -n $ccx ]] || { echo "FAIL: ccx is missing (calculix-ccx)"; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/out"
"$tool" fixtures "$work/out"
# Nothing but the finished files: no temporaries left behind.
if ls -A "$work/out" | grep -q '^\.'; then
  echo "FAIL: temporary files left in the output directory:"; ls -A "$work/out"; exit 1
fi

# Directories no file can be created in (even by root): a clear error that
# names the file, and nothing left behind.
for bad in "$work/no/such/dir" /proc/self; do
  if out=$("$tool" fixtures "$bad" 2>&1); then
    echo "FAIL: writing into $bad succeeded"; exit 1
  fi
  [[ $out == *"$bad/hex_block.inp"* ]] || { echo "FAIL: the error does not name the file: $out"; exit 1; }
  echo "expected failure: $out"
done
[[ ! -e $work/no ]] || { echo "FAIL: $work/no was created"; exit 1; }

cd "$work"
"$py" "$checker" "$work/out" "$gmsh" "$ccx"
