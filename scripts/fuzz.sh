#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# Builds the libFuzzer harnesses (fuzz/) with clang-14, ASan and UBSan into
# build-fuzz/ and runs each for SECONDS (default 60) on a copy of its
# committed corpus; a crash, leak, hang or sanitizer report fails the run and
# leaves the reproducer in build-fuzz/findings/HARNESS/. New inputs stay in
# build-fuzz/corpus/ (the committed corpus changes only by hand).
# Usage: scripts/fuzz.sh [SECONDS] [HARNESS...]   (nrrd inp manifest config image control)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(nrrd inp manifest config image control)
command -v clang++-14 >/dev/null && [ -e /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/libclang_rt.fuzzer-x86_64.a ] || {
  echo "fuzz.sh: needs clang-14 and libfuzzer-14-dev (apt-get install clang-14 libfuzzer-14-dev)"; exit 1; }
build=build-fuzz
launcher=()
if command -v ccache >/dev/null; then  # as in scripts/build.sh: clones in other folders share the cache
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$build" -G Ninja "${launcher[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DWOOD3D_FUZZ=ON -DWOOD3D_BUILD_TESTS=OFF -DWOOD3D_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" -j2 --target "${harnesses[@]/#/fuzz_}"
status=0
for h in "${harnesses[@]}"; do
  mkdir -p "$build/corpus/$h" "$build/findings/$h"
  cp -n fuzz/corpus/"$h"/* "$build/corpus/$h/" 2>/dev/null || true
  echo "fuzz.sh: $h for $seconds s"
  if ! ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1 \
      "$build/fuzz/fuzz_$h" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
      -artifact_prefix="$build/findings/$h/" "$build/corpus/$h" >"$build/fuzz_$h.log" 2>&1; then
    echo "fuzz.sh: $h FOUND A PROBLEM (see $build/fuzz_$h.log and $build/findings/$h/)"
    tail -30 "$build/fuzz_$h.log"
    status=1
  else
    grep -E "^#[0-9]+.*(DONE|pulse)" "$build/fuzz_$h.log" | tail -1
  fi
done
exit $status
