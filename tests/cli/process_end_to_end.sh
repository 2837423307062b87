#!/usr/bin/env bash
# End-to-end checks of `wood3d process` as a user runs it: a simulated session
# in, every output file out with the right sizes, clear errors naming the bad
# file, nothing left behind on failure or interruption, existing output kept.
set -u
wood3d=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$wood3d" simulate --specimen spruce --sections 8 --seed 7 --width 320 --height 256 --output "$work/s" >/dev/null \
  || fail "simulate"
"$wood3d" process --input "$work/s" --output "$work/p" >"$work/stdout" 2>"$work/stderr" || fail "process: $(cat "$work/stderr")"
grep -q "processed 8 sections" "$work/stdout" || fail "summary line: $(cat "$work/stdout")"
[ -s "$work/stderr" ] && fail "stderr is not a terminal, yet process wrote to it: $(cat "$work/stderr")"
for d in registered masks coverage; do
  n=$(ls "$work/p/$d" | wc -l)
  [ "$n" = 8 ] || fail "expected 8 files in $d, found $n"
done
for f in transforms.json report.json volume.nrrd preview/stack_plot.png preview/overlay_before_0000.png \
         preview/overlay_after_0003.png preview/segmentation_0000.png preview/segmentation_0003.png; do
  [ -s "$work/p/$f" ] || fail "missing $f"
done

# Sizes and spacing from the NRRD header, the data length, the JSON schema.
python3 - "$work/p" 320 256 8 0.47 0.47 15 <<'PY' || fail "outputs of the plain run"
import json, sys, struct
out, w, h, d = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
sp = [float(x) for x in sys.argv[5:8]]
data = open(out + '/volume.nrrd', 'rb').read()
head, _, body = data.partition(b'\n\n')
fields = dict(l.split(': ', 1) for l in head.decode().split('\n')[1:] if not l.startswith('#'))
assert fields['type'] == 'uint8' and fields['dimension'] == '3' and fields['encoding'] == 'raw', fields
assert [int(x) for x in fields['sizes'].split()] == [w, h, d], fields['sizes']
dirs = [[float(v) for v in t.strip('()').split(',')] for t in fields['space directions'].split()]
assert [dirs[0][0], dirs[1][1], dirs[2][2]] == sp, dirs
assert fields['space units'] == '"um" "um" "um"'
assert len(body) == w * h * d, (len(body), w * h * d)
assert set(body) <= {0, 1}, set(body)
t = json.load(open(out + '/transforms.json'))
assert list(t) == ['reference', 'field_format', 'sections'] and t['reference'] == 0
assert [s['file'] for s in t['sections']] == ['%04d.png' % k for k in range(d)]
fields = 0
for s in t['sections']:
    assert list(s) == ['index', 'file', 'matrix', 'field', 'confidence', 'verdict'], list(s)
    assert len(s['matrix']) == 2 and all(len(r) == 3 for r in s['matrix'])
    assert s['verdict'] in ('ok', 'low_confidence', 'failed')
    if s['field'] is None:
        continue
    # The field's file, read as its format says: float, 2 x nx x ny, a B-spline on the frame.
    raw = open(out + '/' + s['field'], 'rb').read()
    head, _, body = raw.partition(b'\n\n')
    f = dict(l.split(':', 1) for l in head.decode().split('\n')[1:] if not l.startswith('#'))
    two, nx, ny = [int(x) for x in f['sizes'].split()]
    step = float(f['spacing_px'].lstrip('='))
    assert f['type'].strip() == 'float' and two == 2 and len(body) == 8 * nx * ny, (f, len(body))
    assert nx == -(-(w - 1) // step) + 3 and [int(x) for x in f['frame_px'].lstrip('=').split()] == [w, h], f
    assert all(abs(v) < 50 for v in struct.unpack('<%df' % (2 * nx * ny), body))
    fields += 1
assert fields >= d // 2, fields
r = json.load(open(out + '/report.json'))
assert r['summary']['volume']['voxels'] == w * h * d
assert sum(r['summary']['verdicts'].values()) == d
png = open(out + '/preview/stack_plot.png', 'rb').read(26)
assert png[:8] == b'\x89PNG\r\n\x1a\n' and struct.unpack('>II', png[16:24]) == (960, 480)
PY

# teem's unu (the NRRD format's reference implementation, Debian's teem-apps)
# reads volume.nrrd: its sizes, and the voxels unchanged when it writes them back.
command -v teem-unu >/dev/null || fail "teem-unu is missing (scripts/install-deps.sh installs teem-apps)"
teem-unu head "$work/p/volume.nrrd" | grep -q "^sizes: 320 256 8" || fail "unu head: $(teem-unu head "$work/p/volume.nrrd" 2>&1)"
teem-unu save -i "$work/p/volume.nrrd" -f nrrd -e raw -o "$work/unu.nrrd" || fail "unu could not read volume.nrrd"
python3 - "$work/p/volume.nrrd" "$work/unu.nrrd" <<'PY' || fail "unu's copy of volume.nrrd differs"
import sys
a, b = (open(f, 'rb').read().partition(b'\n\n')[2] for f in sys.argv[1:3])
assert len(a) == 320 * 256 * 8 and a == b, (len(a), len(b))
PY

# ROI and binning change the volume's sizes and spacing, not the transforms.
"$wood3d" process --input "$work/s" --output "$work/b" --roi 40,32,200,160 --bin 2 --spacing 0.5,0.5,20 \
  --motion rigid --threshold binary --k 1.5 >/dev/null || fail "process with --roi --bin"
python3 - "$work/b" 100 80 8 1 1 20 <<'PY' || fail "sizes/spacing with --roi 40,32,200,160 --bin 2 --spacing 0.5,0.5,20"
import sys
out, w, h, d = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
head = open(out + '/volume.nrrd', 'rb').read().partition(b'\n\n')[0].decode()
assert 'sizes: %d %d %d\n' % (w, h, d) in head, head
assert 'space directions: (1,0,0) (0,1,0) (0,0,20)\n' in head, head
assert '# motion model: rigid\n' in head and '# threshold method: binary\n' in head, head
PY

expect_error() {  # expect_error "message part" args...
  local want=$1; shift
  local out
  out=$("$wood3d" "$@" 2>&1) && fail "expected failure: $*"
  grep -qF -- "$want" <<<"$out" || fail "message for '$*' lacks '$want': $out"
}
mkdir -p "$work/empty/sub"
echo '{}' >"$work/empty/manifest.json"
expect_error "no such directory" process --input "$work/nothere" --output "$work/x"
expect_error "no section images" process --input "$work/empty" --output "$work/x"
expect_error "unknown motion model 'wobbly'" process --input "$work/s" --output "$work/x" --motion wobbly
expect_error "--roi '1,2,3': expected x,y,w,h" process --input "$work/s" --output "$work/x" --roi 1,2,3
expect_error "use them with --threshold binary" process --input "$work/s" --output "$work/x" --th2 0.5
expect_error "lies outside" process --input "$work/s" --output "$work/x" --roi 300,0,100,100
expect_error "--unmoved-px = -1: must be in 0..50" process --input "$work/s" --output "$work/x" --unmoved-px -1
mkdir "$work/bad" && cp "$work/s"/000[0-4].png "$work/bad/"
head -c 200 "$work/s/0002.png" >"$work/bad/0002.png"
expect_error "$work/bad/0002.png" process --input "$work/bad" --output "$work/x"
[ -e "$work/x" ] && fail "a failed run left $work/x behind"
"$wood3d" process --input "$work/bad" --output "$work/x" --skip-bad >"$work/stdout" || fail "--skip-bad run"
grep -q "4 sections.*1 files skipped" "$work/stdout" || fail "skip summary: $(cat "$work/stdout")"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert [s['file'] for s in r['skipped']]==['0002.png'], r['skipped']" \
  "$work/x/report.json" || fail "skipped file not recorded"

# An existing output stays as it was without --force; with it, it is replaced.
cp "$work/p/transforms.json" "$work/keep.json"
expect_error "already exists" process --input "$work/bad" --output "$work/p" --skip-bad
cmp -s "$work/p/transforms.json" "$work/keep.json" || fail "refused run touched the existing output"
"$wood3d" process --input "$work/bad" --output "$work/p" --skip-bad --force >/dev/null || fail "--force"
[ "$(ls "$work/p/masks" | wc -l)" = 4 ] || fail "--force did not replace the output"
[ "$(ls -A "$work" | grep -c partial || true)" = 0 ] || fail "partial directories left behind"

# Interrupted: SIGINT mid-run leaves nothing that looks complete.
"$wood3d" simulate --specimen walnut --sections 40 --seed 3 --width 640 --height 512 --output "$work/long" >/dev/null \
  || fail "simulate long"
"$wood3d" process --input "$work/long" --output "$work/int" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 400); do  # until a few sections are written (at most 20 s)
  n=$(ls "$work"/.int.partial-*/masks 2>/dev/null | wc -l)
  [ "$n" -ge 3 ] && break
  sleep 0.05
done
[ "$n" -ge 3 ] || fail "the long run never got going"
kill -INT $pid
wait $pid && fail "interrupted run exited 0"
[ -e "$work/int" ] && fail "interrupted run left an output directory"
[ "$(ls -A "$work" | grep -c partial || true)" = 0 ] || fail "interrupted run left a partial directory"
echo "process end-to-end: all checks passed"
