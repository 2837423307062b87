#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The meshes checked by a real solver, end to end through the installed
# command: exact honeycomb and spruce volumes (wood3d phantom), meshed as
# hex, tet and octree (wood3d mesh), compressed in CalculiX (wood3d
# analyze); then the figures are checked by check_mechanics.py. Also the bad
# inputs of `wood3d mesh`: each a clear error and no output file.
# Usage: mesh_mechanics.sh WOOD3D CHECK_MECHANICS_PY
set -euo pipefail
wood3d=$(realpath "$1")
source "$(dirname "$(realpath "${BASH_SOURCE[0]}")")/expect_error.sh"
checker=$(realpath "$2")
command -v ccx >/dev/null || { echo "FAIL: ccx is missing (calculix-ccx)"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
run() { echo "+ wood3d $*"; "$wood3d" "$@"; }

# Honeycomb, 4 x 2 periods of the lattice (160 x 138.6 um), 4 layers of 1 um.
run phantom --specimen honeycomb --size 160,139,4 --voxel 1,0.996864,1 --output hc.nrrd
run mesh --volume hc.nrrd --type hex --output hex.inp
run mesh --volume hc.nrrd --type tet --output tet.inp
run mesh --volume hc.nrrd --type octree --output octree.inp
for m in hex tet octree; do
  run analyze --mesh $m.inp --test compression-z --strain 0.001 --E 10000 --nu 0.3 --output $m-z
done
# In plane the honeycomb bends: a larger window (16 x 8 periods, one layer)
# and incompatible-mode hexahedra, which do not lock in bending.
run phantom --specimen honeycomb --size 640,556,1 --voxel 1,0.996864,1 --output plane.nrrd
run mesh --volume plane.nrrd --type hex --c3d8i --output plane.inp
run analyze --mesh plane.inp --test compression-x --E 10000 --nu 0.3 --output plane-x
run analyze --mesh plane.inp --test compression-y --E 10000 --nu 0.3 --output plane-y
[[ -s plane-x/displacement.vtu ]] || { echo "FAIL: no displacement.vtu"; exit 1; }
# The octree's ties in bending: on the same voxels its displacement space is
# a subspace of the uniform mesh's (coarse leaves tied to their corners), so
# it can only be as stiff or stiffer; softer would mean a lost force or tie.
run phantom --specimen honeycomb --size 160,139,2 --voxel 1,0.996864,1 --output small.nrrd
run mesh --volume small.nrrd --type hex --output small-hex.inp
run mesh --volume small.nrrd --type octree --output small-octree.inp
run mesh --volume small.nrrd --type tet --lumen --output small-tet-lumen.msh
for m in hex octree; do
  for t in x y; do run analyze --mesh small-$m.inp --test compression-$t --E 10000 --nu 0.3 --output small-$m-$t; done
done
# The three mesh types in bending, each with about eight elements through
# the 4 um wall: hexahedra C3D8I refined 2 x per voxel, TetGen's quadratic
# tetrahedra, the octree with a fine surface on the voxels refined 4 x
# (2 x 1 periods, 2 layers: the same solid for all three).
run phantom --specimen honeycomb --size 80,70,2 --voxel 1,0.996864,1 --output bend.nrrd
run mesh --volume bend.nrrd --type hex --c3d8i --refine 2 --output bend-hex.inp
run mesh --volume bend.nrrd --type tet --quadratic --output bend-tet.inp
run mesh --volume bend.nrrd --type octree --c3d8i --refine 4 --surface-level 0 --output bend-octree.inp
for m in hex tet octree; do
  for t in x y; do run analyze --mesh bend-$m.inp --test compression-$t --E 10000 --nu 0.3 --output bend-$m-$t; done
done

# Spruce: 128 x 128 pixels x 8 sections at 0.47 x 0.47 x 15 um, binned 2.
run phantom --specimen spruce --size 128,128,8 --voxel 0.47,0.47,15 --output spruce.nrrd
for m in hex tet octree; do
  run mesh --volume spruce.nrrd --type $m --bin 2 --output spruce-$m.inp
done
# The octree against the uniform mesh at the volume's own pixel (0.47 um,
# 64 x 64 pixels x 1 section subdivided 32): fewer elements, the same
# stiffness in x, y and z (C3D8I, the octree with a fine surface).
run phantom --specimen spruce --size 64,64,1 --voxel 0.47,0.47,15 --seed 2 --output native.nrrd
run mesh --volume native.nrrd --type hex --c3d8i --output native-hex.inp
run mesh --volume native.nrrd --type octree --c3d8i --surface-level 0 --output native-octree.inp
for m in hex octree; do
  for t in x y z; do run analyze --mesh native-$m.inp --test compression-$t --E 10000 --nu 0.3 --output native-$m-$t; done
done
# Coarse binning: a majority vote cuts a thin wall here, the preserving rule does not.
run mesh --volume spruce.nrrd --type hex --bin 8 --bin-rule majority --output spruce-bin8-majority.inp
run mesh --volume spruce.nrrd --type hex --bin 8 --bin-rule preserve --output spruce-bin8-preserve.inp

# The same meshes in the other formats, for meshio and gmsh (check_mechanics.py).
run mesh --volume hc.nrrd --type hex --output hex.msh
run mesh --volume hc.nrrd --type tet --quadratic --output tet10.vtu
run mesh --volume hc.nrrd --type tet --output tet.msh
run mesh --volume hc.nrrd --type octree --output octree.vtu
run mesh --volume hc.nrrd --type octree --output octree.cdb
gmsh -check tet.msh > gmsh-tet.log 2>&1 || { echo "FAIL: gmsh -check tet.msh"; cat gmsh-tet.log; exit 1; }
gmsh -check hex.msh > gmsh-hex.log 2>&1 || { echo "FAIL: gmsh -check hex.msh"; cat gmsh-hex.log; exit 1; }
grep -q -i "error" gmsh-tet.log gmsh-hex.log && { echo "FAIL: gmsh reported an error"; exit 1; }

/usr/bin/python3 "$checker" "$work"

# A column that spans the box and a cube floating beside it: the cube is
# held fixed (a singular system otherwise) and the column alone gives E.
/usr/bin/python3 - <<'PY'
labels = bytearray(10 * 10 * 6)
for z in range(6):
    for y in range(10):
        for x in range(10):
            if (x < 4 and y < 4) or (2 <= z < 4 and 6 <= y < 8 and 6 <= x < 8):
                labels[(z * 10 + y) * 10 + x] = 1
with open("float.nrrd", "wb") as f:
    f.write(b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 10 10 6\n"
            b"space directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n")
    f.write(bytes(labels))
PY
run mesh --volume float.nrrd --type hex --output float.inp
run analyze --mesh float.inp --test compression-z --E 1000 --nu 0.3 --output float-z
/usr/bin/python3 - <<'PY'
import json, sys
r = json.load(open("float-z/result.json"))
# The column is 4 x 4 of the 8 x 8 bounding face the floating cube widens.
ok = r["floating_components_held_fixed"] == 1 and abs(r["relative_modulus"] - 0.25) < 1e-6
print(("ok    " if ok else "FAIL  ") + f"floating cube held fixed: {r['floating_components_held_fixed']} component(s), "
      f"E/E_s = {r['relative_modulus']:.6f} (0.25 expected)")
sys.exit(0 if ok else 1)
PY

# ---- bad input: a clear error naming the problem, and no output file -----
/usr/bin/python3 - <<'PY'
import re
def nrrd(path, data, spacing="(1,0,0) (0,1,0) (0,0,1)"):
    with open(path, "wb") as f:
        f.write(("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 2\n"
                 f"space directions: {spacing}\nencoding: raw\nendian: little\n\n").encode())
        f.write(bytes(data))
nrrd("empty.nrrd", [0] * 32)
nrrd("solid.nrrd", [1] * 32)
nrrd("flat.nrrd", [1, 0] * 16, "(1,0,0) (0,1,0) (0,0,0)")
PY
expect_error "no solid voxel" mesh --volume empty.nrrd --type hex --output out.inp
expect_error "solid everywhere" mesh --volume solid.nrrd --type tet --output out.inp
expect_error "spacing" mesh --volume flat.nrrd --type octree --output out.inp
# hc.nrrd's 89 kB of voxels fit in 0.0001 GiB (107 kB); the meshes do not.
expect_error "would need about" mesh --volume hc.nrrd --type tet --max-memory 0.0001 --output out.vtu
expect_error "would need about" mesh --volume hc.nrrd --type hex --max-memory 0.0001 --output out.msh
expect_error "need 86.9 kB in memory, more than the limit of 10.5 kB (--max-memory)" \
  mesh --volume hc.nrrd --type hex --max-memory 0.00001 --output out.msh
expect_error "--type" mesh --volume hc.nrrd --type prism --output out.inp
expect_error "exists" mesh --volume hc.nrrd --type hex --output hex.inp
expect_error "no such file" analyze --mesh missing.inp
ls out.* 2>/dev/null && { echo "FAIL: a failed run left an output file"; exit 1; }
ls -A | grep -q '^\.' && { echo "FAIL: temporary files left behind"; ls -A; exit 1; }
echo "mesh_mechanics: all passed"
