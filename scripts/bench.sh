#!/usr/bin/env bash
# Builds and runs the benchmarks on one core (taskset), printing the table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=${WOOD3D_BUILD_DIR:-build}
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  taskset -c 0 "$b" --benchmark_counters_tabular=true "$@"
done
