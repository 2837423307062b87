#!/usr/bin/env bash
# End-to-end checks of `wood3d simulate` as a user runs it: full-size images,
# byte-identical output for the same seed, clear errors and no leftovers.
set -u
wood3d=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$wood3d" simulate --specimen spruce --sections 3 --seed 42 --output "$work/a" >/dev/null || fail "first run"
"$wood3d" simulate --specimen spruce --sections 3 --seed 42 --output "$work/b" >/dev/null || fail "second run"
diff -r "$work/a" "$work/b" >/dev/null || fail "same seed gave different files"
"$wood3d" simulate --specimen spruce --sections 3 --seed 43 --output "$work/c" >/dev/null || fail "third run"
cmp -s "$work/a/0001.png" "$work/c/0001.png" && fail "different seeds gave the same image"
n=$(ls "$work/a"/*.png | wc -l)
[ "$n" = 3 ] || fail "expected 3 sections, found $n"
python3 - "$work/a/0000.png" <<'PY' || fail "section is not a 1280x1024 RGB PNG"
import struct, sys
data = open(sys.argv[1], 'rb').read(33)
assert data[:8] == b'\x89PNG\r\n\x1a\n'
w, h, depth, colour = struct.unpack('>IIBB', data[16:26])
assert (w, h, depth, colour) == (1280, 1024, 8, 2), (w, h, depth, colour)
PY

expect_error() {  # expect_error "message part" args...
  local want=$1; shift
  local out
  out=$("$wood3d" "$@" 2>&1) && fail "expected failure: $*"
  grep -q -- "$want" <<<"$out" || fail "message for '$*' lacks '$want': $out"
}
expect_error "unknown specimen 'oak'" simulate --specimen oak --sections 2 --output "$work/x"
expect_error "--sections = 0" simulate --specimen walnut --sections 0 --output "$work/x"
expect_error "unknown disturbance 'sparkle'" simulate --specimen walnut --sections 2 --disable sparkle --output "$work/x"
expect_error "already exists" simulate --specimen walnut --sections 2 --output "$work/a"
expect_error "parent directory does not exist" simulate --specimen walnut --sections 2 --output "$work/no/such/dir"
[ -e "$work/x" ] && fail "a failed run left $work/x behind"
leftover=$(ls -A "$work" | grep -c partial || true)
[ "$leftover" = 0 ] || fail "partial directories left behind"
cmp -s "$work/a/0000.png" "$work/b/0000.png" || fail "refused run touched the existing output"

# Interrupted: SIGINT mid-run leaves nothing that looks complete.
"$wood3d" simulate --specimen walnut --sections 400 --output "$work/int" >/dev/null 2>&1 &
pid=$!
sleep 1.5
kill -INT $pid
wait $pid && fail "interrupted run exited 0"
[ -e "$work/int" ] && fail "interrupted run left an output directory"
[ "$(ls -A "$work" | grep -c partial || true)" = 0 ] || fail "interrupted run left a partial directory"
echo "simulate end-to-end: all checks passed"
