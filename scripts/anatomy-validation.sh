#!/usr/bin/env bash
# The validation tables of docs/anatomy.md, regenerated: runs the anatomy
# tests (tests/anatomy: drawn lattices, the simulator's sections against their
# generators, the 3D validation volumes) and prints every `validation | …`
# line they write as a Markdown table "case | known | measured | error".
# The tests' own bounds decide pass or fail; this script exits non-zero when
# any of them fails. Needs a build (scripts/build.sh) in ./build or
# $WOOD3D_BUILD_DIR.
#
#   scripts/anatomy-validation.sh [gtest filter, default: every anatomy test]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${WOOD3D_BUILD_DIR:-build}
tests="$build/tests/anatomy_tests"
[[ -x "$tests" ]] || { echo "anatomy-validation: $tests not built (scripts/build.sh)" >&2; exit 2; }
out=$(mktemp)
trap 'rm -f "$out"' EXIT
status=0
"$tests" --gtest_filter="${1:-*}" >"$out" 2>&1 || status=$?
echo "| case | known | measured | error |"
echo "|---|---|---|---|"
grep '^validation | ' "$out" | sed 's/^validation //'
grep -E '^\[  (PASSED|FAILED) ' "$out" | sed 's/^/# /' >&2
exit "$status"
