#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# `wood3d mesh --smooth` end to end on a phantom (a few seconds): the hex
# mesh is built whole, smoothed, and its quality report shows every element
# at the scaled Jacobian limit; the smoothing figures are in the report; the
# option is refused where it does not apply, with no output left behind.
# Usage: mesh_smoothing.sh WOOD3D
set -euo pipefail
wood3d=$(realpath "$1")
source "$(dirname "$(realpath "${BASH_SOURCE[0]}")")/expect_error.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
run() { echo "+ wood3d $*"; "$wood3d" "$@"; }

# Spruce, 128 x 128 pixels x 8 sections binned 4 (1.88 um voxels).
run phantom --specimen spruce --size 128,128,8 --voxel 0.47,0.47,15 --output spruce.nrrd
run mesh --volume spruce.nrrd --type hex --bin 4 --smooth 10 --output smooth.inp
run mesh --volume spruce.nrrd --type hex --bin 4 --smooth 10 --smooth-min-jacobian 0.5 --output strict.vtu
run mesh --volume spruce.nrrd --type hex --bin 4 --lumen --smooth 10 --output lumen.msh
run mesh --volume spruce.nrrd --type hex --bin 4 --output plain.inp

/usr/bin/python3 - <<'PY'
import json, sys
failed = False
def check(ok, text):
    global failed
    print(("ok    " if ok else "FAIL  ") + text)
    failed |= not ok
for name, limit in (("smooth.inp", 0.2), ("strict.vtu", 0.5), ("lumen.msh", 0.2)):
    r = json.load(open(name + ".report.json"))
    q = json.load(open(name + ".quality.json"))
    s = r["smoothing"]
    sj = q["scaled_jacobian"]["min"]
    check(sj >= limit and s["min_scaled_jacobian_after"] == sj,
          f"{name}: quality min scaled Jacobian {sj:.4f} >= {limit} (smoother says {s['min_scaled_jacobian_after']:.4f})")
    check(s["iterations"] == 10 and s["moved_nodes"] > 0.5 * s["surface_nodes"],
          f"{name}: {s['moved_nodes']} of {s['surface_nodes']} surface nodes moved, {s['moves_rejected']} moves cut back "
          f"({s['moves_undone']} undone), wall volume {100 * s['wall_volume_change']:+.3f} %")
    check(abs(s["wall_volume_change"]) < 0.01, f"{name}: wall volume change under 1 %")
    check(q["inverted_elements"] == 0 and q["scaled_jacobian_below_0_2"] == 0, f"{name}: no inverted element, none below 0.2")
    if name == "lumen.msh":
        box = r["grid"][0] * r["grid"][1] * r["grid"][2] * r["voxel_um"][0] * r["voxel_um"][1] * r["voxel_um"][2] * 1e-9
        check(abs(q["volume"] / box - 1) < 1e-9, f"{name}: wall + lumen fill the box ({q['volume']:.9g} of {box:.9g} mm^3)")
plain = json.load(open("plain.inp.report.json"))
check("smoothing" not in plain and plain["quality"]["scaled_jacobian"].startswith("1 for every element"),
      "without --smooth the hex .inp is streamed and not smoothed")
smooth = open("smooth.inp").read()
check("** smoothing: Taubin" in smooth and smooth.count("*NODE") == 1,
      "the smoothed .inp is written whole (one *NODE block) and says how it was smoothed")
sys.exit(1 if failed else 0)
PY

expect_error "--smooth: only the uniform hex mesh" mesh --volume spruce.nrrd --type tet --smooth 10 --output out.inp
expect_error "--smooth: only the uniform hex mesh" mesh --volume spruce.nrrd --type octree --smooth 10 --output out.inp
expect_error "--smooth-min-jacobian 1.5" mesh --volume spruce.nrrd --type hex --smooth 10 --smooth-min-jacobian 1.5 --output out.inp
expect_error "--smooth -1" mesh --volume spruce.nrrd --type hex --smooth -1 --output out.inp
ls out.* 2>/dev/null && { echo "FAIL: a failed run left an output file"; exit 1; }
ls -A | grep -q '^\.' && { echo "FAIL: temporary files left behind"; ls -A; exit 1; }
echo "mesh_smoothing: all passed"
