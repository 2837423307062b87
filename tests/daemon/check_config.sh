#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# wood3dd --check-config FILE: the simulated station passes (exit 0, no session
# written); a bad key and a missing device fail with exit 1 and a message
# naming the file, the key and the value or device.
#   check_config.sh WOOD3DD CONFIG_DIR
set -euo pipefail
wood3dd=$1
config=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

sed "s#^data_dir = .*#data_dir = \"$work/data\"#" "$config/sim.toml" > "$work/sim.toml"
"$wood3dd" --check-config "$work/sim.toml" > "$work/ok.txt" 2>&1 || { cat "$work/ok.txt"; fail "sim.toml refused"; }
grep -q "is usable; no session was opened" "$work/ok.txt" || fail "no verdict line: $(cat "$work/ok.txt")"
[ ! -e "$work/data/sessions" ] || fail "--check-config wrote a session"
echo "ok    sim.toml: usable, nothing written"

sed 's/^exposure_us = 248640/exposure_usec = 248640/' "$work/sim.toml" > "$work/badkey.toml"
set +e
"$wood3dd" --check-config "$work/badkey.toml" > "$work/badkey.txt" 2>&1; rc=$?
set -e
[ $rc -eq 1 ] || fail "bad key: exit $rc, expected 1"
grep -q "badkey.toml.*camera.exposure_usec" "$work/badkey.txt" || fail "bad key not named: $(cat "$work/badkey.txt")"
echo "ok    unknown key refused: $(head -1 "$work/badkey.txt")"

sed 's#^device = .*#device = "/dev/video-wood3d-absent"#' "$config/bench-uvc.toml" > "$work/nodevice.toml"
set +e
"$wood3dd" --check-config "$work/nodevice.toml" > "$work/nodevice.txt" 2>&1; rc=$?
set -e
[ $rc -eq 1 ] || fail "missing device: exit $rc, expected 1"
grep -q 'nodevice.toml: camera.device = "/dev/video-wood3d-absent": open /dev/video-wood3d-absent: No such file' "$work/nodevice.txt" ||
  fail "missing device not named: $(cat "$work/nodevice.txt")"
echo "ok    missing device reported: $(tail -1 "$work/nodevice.txt")"
