#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The unit tests under AddressSanitizer + UndefinedBehaviorSanitizer
# (build-asan/) and the daemon's tests under ThreadSanitizer (build-tsan/),
# both with gcc through ccache like scripts/build.sh. Any report fails the
# run: UBSan does not recover, ASan and TSan exit non-zero. Suppressions
# (third-party code only, each explained) are in scripts/sanitizers/.
# Usage: scripts/check-sanitizers.sh [asan] [tsan]   (default: both)
set -euo pipefail
cd "$(dirname "$0")/.."
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(asan tsan)
supp=$PWD/scripts/sanitizers
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

# configure BUILD_DIR FLAGS: RelWithDebInfo as in scripts/build.sh, no
# benchmarks. Warnings are not errors here: scripts/build.sh holds them, and
# gcc's sanitizer instrumentation brings -Wmaybe-uninitialized false alarms.
configure() {
  cmake -S . -B "$1" -G Ninja "${launcher[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="$2 -fno-omit-frame-pointer" -DCMAKE_EXE_LINKER_FLAGS="$2" \
    -DCMAKE_SHARED_LINKER_FLAGS="$2" -DWOOD3D_BUILD_BENCH=OFF >/dev/null
}

# The unit tests: every GoogleTest case and the fuzz corpora; not the shell
# tests of the installed tools (mesh.*, cli.*_end_to_end, daemon.*, vm.*).
unit_tests='^(mesh\.|cli\.|daemon\.|vm\.)'

run_asan() {
  local t0=$SECONDS
  configure build-asan "-fsanitize=address,undefined -fno-sanitize-recover=undefined"
  cmake --build build-asan -j2 || return 1
  local t1=$SECONDS
  # allocator_may_return_null: an allocation beyond a limit (the TetGen
  # child's RLIMIT_AS) throws std::bad_alloc, as without ASan.
  export ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=1:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1:suppressions=$supp/asan.supp
  export LSAN_OPTIONS=suppressions=$supp/lsan.supp:print_suppressions=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  local rc=0
  ctest --test-dir build-asan -j2 -E "$unit_tests" --output-on-failure --timeout 600 >build-asan/ctest.log 2>&1 || rc=$?
  grep -E "tests passed|tests failed" build-asan/ctest.log || true
  [ $rc -eq 0 ] || grep -E "^\s+[0-9]+ - |ERROR: (Address|Leak)Sanitizer|runtime error" build-asan/ctest.log | head -40
  echo "check-sanitizers: asan+ubsan build $((t1 - t0)) s, tests $((SECONDS - t1)) s, $([ $rc -eq 0 ] && echo clean || echo FINDINGS)"
  return $rc
}

run_tsan() {
  local t0=$SECONDS
  configure build-tsan "-fsanitize=thread"
  cmake --build build-tsan -j2 --target daemon_tests wood3dd wood3d || return 1
  local t1=$SECONDS
  export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp
  local rc=0
  # The daemon's unit tests and the daemon end to end (its control server,
  # pipeline thread and main loop together); kill -9 is the one left out,
  # since it runs the same threads as the session test, twenty times.
  ctest --test-dir build-tsan -j2 -R '^(PipelineWorker\.|ControlApiTest\.|daemon\.)' -E 'daemon\.kill9_resume' \
    --output-on-failure --timeout 900 >build-tsan/ctest.log 2>&1 || rc=$?
  grep -E "tests passed|tests failed" build-tsan/ctest.log || true
  [ $rc -eq 0 ] || grep -E "^\s+[0-9]+ - |WARNING: ThreadSanitizer|SUMMARY: ThreadSanitizer" build-tsan/ctest.log | head -40
  echo "check-sanitizers: tsan build $((t1 - t0)) s, tests $((SECONDS - t1)) s, $([ $rc -eq 0 ] && echo clean || echo FINDINGS)"
  return $rc
}

status=0
for p in "${parts[@]}"; do
  case $p in
    asan) run_asan || status=1 ;;
    tsan) run_tsan || status=1 ;;
    *) echo "check-sanitizers: unknown part '$p' (asan or tsan)"; exit 2 ;;
  esac
done
exit $status
