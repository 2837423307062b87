# SPDX-License-Identifier: AGPL-3.0-or-later
# Sourced by the mesh test scripts: expect_error "text in the message" ARGS...
# runs "$wood3d" ARGS, which must fail with that text in its message.
expect_error() {
  local want=$1; shift
  local out
  if out=$("$wood3d" "$@" 2>&1); then echo "FAIL: wood3d $* succeeded"; exit 1; fi
  [[ $out == *"$want"* ]] || { echo "FAIL: wood3d $*: expected '$want' in: $out"; exit 1; }
  echo "expected error: $out"
}
