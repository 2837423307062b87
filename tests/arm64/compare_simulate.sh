#!/usr/bin/env bash
# Byte-identical across architectures: `wood3d simulate` with every
# disturbance on, run by the host's build and by the arm64 build (under
# qemu-user), must write the same files (PNGs, truth, manifest.json).
#   compare_simulate.sh HOST_WOOD3D ARM64_WOOD3D [SECTIONS]
# (scripts/cross-arm64.sh runs it; docs/arm64.md)
set -u
host=$1 arm=$2 sections=${3:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
for specimen in spruce walnut honeycomb; do
  "$host" simulate --specimen $specimen --sections "$sections" --seed 7 --output "$work/host-$specimen" >/dev/null ||
    fail "host simulate $specimen"
  start=$(date +%s.%N)
  "$arm" simulate --specimen $specimen --sections "$sections" --seed 7 --output "$work/arm64-$specimen" >/dev/null ||
    fail "arm64 simulate $specimen"
  secs=$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$start" "$(date +%s.%N)")
  files=$(cd "$work/host-$specimen" && find . -type f | wc -l)
  if ! diff -r "$work/host-$specimen" "$work/arm64-$specimen" >"$work/diff" 2>&1; then
    cat "$work/diff"
    fail "$specimen: the arm64 build wrote different files from the host's"
  fi
  sum=$(cd "$work/host-$specimen" && find . -type f -name '*.png' | sort | xargs md5sum | md5sum | cut -c1-12)
  echo "compare_simulate: $specimen, $sections sections: $files files byte-identical (md5 of the PNGs' md5s $sum; arm64 run ${secs} s)"
done
