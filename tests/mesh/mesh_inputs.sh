#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# `wood3d mesh` and `wood3d analyze` on the files other tools write and on
# hostile ones, through the installed command: Slicer's gzip NRRD, bzip2, a
# detached .nhdr, 16-bit labels (--label), and refusals with a clear message
# and no output for devices, bad magic, absurd spacing, NaN or tiny limits,
# sizes beyond the memory limit and .inp decks stating huge counts.
# Usage: mesh_inputs.sh WOOD3D
set -euo pipefail
wood3d=$(realpath "$1")
source "$(dirname "$(realpath "${BASH_SOURCE[0]}")")/expect_error.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
/usr/bin/python3 - <<'PY'
import bz2, gzip, struct
# 8 x 8 x 3 voxels: a wall frame around a lumen, values 0 (lumen) and 1 or 2.
def voxels(wall=1):
    out = []
    for z in range(3):
        for y in range(8):
            for x in range(8):
                out.append(wall if x in (0, 1, 6, 7) or y in (0, 1, 6, 7) else 0)
    return out
def header(magic="NRRD0004", type_="uint8", encoding="raw", sizes="8 8 3",
           directions="(1,0,0) (0,1,0) (0,0,15)", extra=""):
    return (f"{magic}\ntype: {type_}\ndimension: 3\nsizes: {sizes}\nspace directions: {directions}\n"
            f"encoding: {encoding}\nendian: little\n{extra}").encode()
raw = bytes(voxels())
open("raw.nrrd", "wb").write(header() + b"\n" + raw)
open("slicer.nrrd", "wb").write(header(encoding="gzip", directions="(0,0.001,0) (-0.001,0,0) (0,0,0.015)",
                                       extra='space units: "mm" "mm" "mm"\n') + b"\n" + gzip.compress(raw))
open("b.nrrd", "wb").write(header(encoding="bzip2") + b"\n" + bz2.compress(raw))
open("v.raw.gz", "wb").write(gzip.compress(raw))
open("v.nhdr", "wb").write(header(encoding="gzip", extra="data file: v.raw.gz\n"))
# uint16 with a third value: two segments as Slicer's label maps have them.
u16 = [v if i % 5 else 2 * v for i, v in enumerate(voxels())]
open("u16.nrrd", "wb").write(header(type_="uint16") + b"\n" + struct.pack("<%dH" % len(u16), *u16))
open("magic9.nrrd", "wb").write(header(magic="NRRD0009") + b"\n" + raw)
open("far.nrrd", "wb").write(header(directions="(1e300,0,0) (0,1e300,0) (0,0,1e300)") + b"\n" + raw)
open("huge.nrrd", "wb").write(header(encoding="gzip", sizes="100000 100000 100000") + b"\n" + gzip.compress(raw))
one_hex = ("*NODE\n" + "".join(f"{i + 1}, {i & 1}, {(i >> 1) & 1}, {(i >> 2) & 1}\n" for i in range(8)) +
           "*ELEMENT, TYPE=C3D8, ELSET=WALL\n1, 1, 2, 4, 3, 5, 6, 8, 7\n")
open("eq.inp", "w").write(one_hex + "*EQUATION\n1431655766\n1, 1, 1.0, 2, 1, -1.0\n")
open("gen.inp", "w").write(one_hex + "*ELSET, ELSET=LUMEN, GENERATE\n1, 1000000000\n")
PY
# The same 8 x 8 x 3 frame whatever the encoding and wherever the data.
for v in raw.nrrd slicer.nrrd b.nrrd v.nhdr; do
  "$wood3d" mesh --volume "$v" --type hex --subdivide 1 --output "${v%.*}.inp" >"$v.log" 2>&1 || { cat "$v.log"; echo "FAIL: $v"; exit 1; }
  grep -q " 144 elements" "$v.log" || { cat "$v.log"; echo "FAIL: $v: not the 144 wall voxels"; exit 1; }
done
# Slicer's axes in mm are the same spacing as the raw file's in um.
cmp <(grep -v '^\*\*' raw.inp) <(grep -v '^\*\*' slicer.inp) || { echo "FAIL: Slicer's gzip file meshes differently"; exit 1; }
# 16-bit labels: nonzero is wall, with a warning naming the values; --label picks.
out=$("$wood3d" mesh --volume u16.nrrd --type hex --subdivide 1 --output u16.inp 2>&1)
[[ $out == *"3 distinct values (0, 1, 2); every nonzero one is meshed as wall: say which are with --label"* ]] \
  || { echo "FAIL: no warning for three values: $out"; exit 1; }
out=$("$wood3d" mesh --volume u16.nrrd --type hex --subdivide 1 --label 1,2 --output u16b.inp 2>&1)
[[ $out != *"distinct values"* ]] || { echo "FAIL: a warning despite --label: $out"; exit 1; }
out=$("$wood3d" mesh --volume u16.nrrd --type hex --subdivide 1 --label 2 --output u16c.inp 2>&1)
# 30 voxels of value 2, each 1 x 1 x 15 um: 4.5e-7 mm^3 of input solid.
/usr/bin/python3 -c 'import json,sys; v=json.load(open(sys.argv[1]))["input_solid_volume_mm3"]; assert abs(v - 4.5e-7) < 1e-12, v' \
  u16c.inp.report.json || { echo "FAIL: --label 2 is not the 30 voxels of value 2"; exit 1; }

expect_error "/dev/zero: a character device" mesh --volume /dev/zero --type hex --output out.inp
expect_error "magic NRRD0001 to NRRD0005" mesh --volume magic9.nrrd --type hex --output out.inp
expect_error "expected 1e-6 µm to 1e6 µm" mesh --volume far.nrrd --type tet --output out.inp
expect_error "(--max-memory)" mesh --volume huge.nrrd --type hex --output out.inp
expect_error "--max-memory nan: expected GiB" mesh --volume raw.nrrd --type hex --max-memory nan --output out.inp
expect_error "--max-edge -1: expected a length" mesh --volume raw.nrrd --type tet --max-edge -1 --output out.inp
expect_error "--max-edge 1e-09: expected at least a quarter of the smallest voxel edge" \
  mesh --volume raw.nrrd --type tet --max-edge 1e-9 --output out.inp
expect_error "would need about" mesh --volume raw.nrrd --type tet --max-edge 0.3 --max-memory 0.01 --output out.inp
expect_error "--label 70000: expected values from -32768 to 65535" mesh --volume raw.nrrd --label 70000 --output out.inp
expect_error "eq.inp:13: *EQUATION: 1431655766 terms, expected 1 to 1000" \
  analyze --mesh eq.inp --test compression-z --strain 0.001 --E 10000 --nu 0.3 --output eq
expect_error "GENERATE 1, 1000000000 names 1000000000 elements, the mesh has 1" \
  analyze --mesh gen.inp --test compression-z --strain 0.001 --E 10000 --nu 0.3 --output gen
ls out.* 2>/dev/null && { echo "FAIL: a failed run left an output file"; exit 1; }
ls -A | grep -q '^\.' && { echo "FAIL: temporary files left behind"; ls -A; exit 1; }
echo "mesh_inputs: all passed"
