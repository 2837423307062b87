# SPDX-License-Identifier: AGPL-3.0-or-later
"""Checks of the honeycomb and spruce mesh runs made by mesh_mechanics.sh.

Each check prints its figures, so that the test log is the measurement.
Usage: check_mechanics.py WORK_DIR (the script's working directory)
"""
import json
import math
import os
import sys

work = sys.argv[1]
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def load(path):
    with open(os.path.join(work, path)) as f:
        return json.load(f)


def nrrd_field(path, key):
    with open(os.path.join(work, path), "rb") as f:
        for raw in f:
            line = raw.decode("utf-8", "replace").rstrip("\n")
            if not line:
                break
            if line.startswith("# " + key + ": "):
                return line.split(": ", 1)[1]
    raise KeyError(key)


# --- axial: E_z / E_s equals the solid fraction, for every mesh type -------
phi = float(nrrd_field("hc.nrrd", "exact_solid_fraction"))
moduli = {}
for mesh in ("hex", "tet", "octree"):
    report = load(mesh + ".inp.report.json")
    result = load(mesh + "-z/result.json")
    e = result["relative_modulus"]
    moduli[mesh] = e
    voxel_phi = report["voxel_volume_mm3"] / (result["area_mm2"] * result["length_mm"])
    check(abs(e - phi) <= 0.02 * phi,
          f"{mesh}: E_z/E_s = {e:.5f}, honeycomb solid fraction {phi:.5f} ({100 * (e - phi) / phi:+.2f} %), "
          f"voxel solid fraction {voxel_phi:.5f}")
    check(abs(report["mesh_volume_mm3"] - report["voxel_volume_mm3"]) <= 0.02 * report["voxel_volume_mm3"],
          f"{mesh}: mesh volume {report['mesh_volume_mm3']:.6g} mm^3 vs voxels {report['voxel_volume_mm3']:.6g}")
    check(report["components_before"] == report["components_after"] == 1,
          f"{mesh}: components {report['components_before']} -> {report['components_after']}")
    check(not result["solver_warnings"], f"{mesh}: ccx warnings: {result['solver_warnings']}")
spread = (max(moduli.values()) - min(moduli.values())) / min(moduli.values())
check(spread <= 0.03, f"E_z of hex, tet, octree agree within {100 * spread:.3f} % (limit 3 %)")

octree = load("octree.inp.report.json")
check(octree["elements"] * 2 <= octree["uniform_hex_elements"],
      f"octree: {octree['elements']} elements vs {octree['uniform_hex_elements']} uniform hexahedra")

# --- in-plane: E_x and E_y agree; reported against Gibson and Ashby -------
ex = load("plane-x/result.json")["relative_modulus"]
ey = load("plane-y/result.json")["relative_modulus"]
apothem = 20.0
wall = 4.0
edge = 2 * apothem / math.sqrt(3)  # hexagon side, wall mid-line
ga = 2.31 * (wall / edge) ** 3
diff = abs(ex - ey) / ((ex + ey) / 2)
check(diff <= 0.05, f"in plane (hex C3D8I, 16 x 8 periods): E_x/E_s = {ex:.5f}, E_y/E_s = {ey:.5f}, "
      f"differ by {100 * diff:.2f} % (limit 5 %)")
print(f"info  Gibson-Ashby 2.31 (t/l)^3 = {ga:.5f} (t/l = {wall / edge:.4f}); "
      f"E_x/GA = {ex / ga:.3f}, E_y/GA = {ey / ga:.3f}")

# --- the octree in bending: never softer than the uniform mesh it coarsens --
for t in ("x", "y"):
    e_hex = load(f"small-hex-{t}/result.json")["relative_modulus"]
    e_oct = load(f"small-octree-{t}/result.json")["relative_modulus"]
    check(e_oct >= e_hex * (1 - 1e-6),
          f"honeycomb 4 x 2 periods, C3D8, E_{t}/E_s: octree {e_oct:.5f} >= hex {e_hex:.5f} "
          f"({100 * (e_oct - e_hex) / e_hex:+.1f} %: coarse leaves at the surface stiffen bending)")

# --- the three mesh types in bending, at about eight elements through the wall
for t in ("x", "y"):
    e = {m: load(f"bend-{m}-{t}/result.json")["relative_modulus"] for m in ("hex", "tet", "octree")}
    spread = (max(e.values()) - min(e.values())) / min(e.values())
    check(spread <= 0.03, f"honeycomb 2 x 1 periods in bending, E_{t}/E_s: hex C3D8I (refine 2) {e['hex']:.5f}, "
          f"tet10 {e['tet']:.5f}, octree C3D8I (refine 4, fine surface) {e['octree']:.5f}: "
          f"spread {100 * spread:.2f} % (limit 3 %)")

# --- spruce at 0.47 um: the octree (fine surface) against the uniform mesh ---
hexr, octr = load("native-hex.inp.report.json"), load("native-octree.inp.report.json")
ratio = hexr["elements"] / octr["elements"]
check(ratio >= 3 and octr["uniform_hex_elements"] == hexr["elements"],
      f"spruce 0.47 um: octree {octr['elements']} elements vs {hexr['elements']} hexahedra ({ratio:.2f}x fewer, 3x asked)")
for t in ("x", "y", "z"):
    e_hex = load(f"native-hex-{t}/result.json")["relative_modulus"]
    e_oct = load(f"native-octree-{t}/result.json")["relative_modulus"]
    check(abs(e_oct - e_hex) <= 0.03 * e_hex,
          f"spruce 0.47 um, E_{t}/E_s: octree {e_oct:.5f} vs hex {e_hex:.5f} ({100 * (e_oct - e_hex) / e_hex:+.2f} %, limit 3 %)")

# --- TetGen with the lumen as a second region: wall + lumen fill the box ----
r = load("small-tet-lumen.msh.report.json")
box = r["grid"][0] * r["grid"][1] * r["grid"][2] * r["voxel_um"][0] * r["voxel_um"][1] * r["voxel_um"][2] * 1e-9
filled = r["mesh_volume_mm3"] + r["lumen_volume_mm3"]
check(abs(r["mesh_volume_mm3"] - r["voxel_volume_mm3"]) <= 1e-9 * box and abs(filled - box) <= 1e-9 * box
      and r["lumen_elements"] > 0 and r["wall_elements"] + r["lumen_elements"] == r["elements"],
      f"tet --lumen: {r['wall_elements']} wall + {r['lumen_elements']} lumen tetrahedra, wall {r['mesh_volume_mm3']:.6g} mm^3 "
      f"(voxels {r['voxel_volume_mm3']:.6g}), wall + lumen {filled:.6g} of the box's {box:.6g}")

# --- every analysis: the reaction does the work the strain energy stores --
for entry in sorted(os.listdir(work)):
    path = os.path.join(work, entry, "result.json")
    if not os.path.isfile(path):
        continue
    r = load(path)
    e_f, e_u = r["apparent_modulus_mpa"], r["energy_modulus_mpa"]
    check(abs(e_f - e_u) <= 1e-4 * abs(e_f),
          f"{entry}: modulus from the reaction {e_f:.6g} MPa, from the strain energy {e_u:.6g} MPa")

# --- spruce: every mesh type keeps the component count -------------------
for mesh in ("hex", "tet", "octree"):
    report = load("spruce-" + mesh + ".inp.report.json")
    check(report["components_input"] == report["components_before"] == report["components_after"],
          f"spruce {mesh}: components {report['components_input']} (input) -> {report['components_before']} "
          f"(binned 2) -> {report['components_after']} (mesh), "
          f"{report['elements']} elements, repaired {report['repaired_voxels']} voxels")

majority = load("spruce-bin8-majority.inp.report.json")
preserve = load("spruce-bin8-preserve.inp.report.json")
check(preserve["components_input"] == preserve["components_before"] == 1 and majority["components_before"] > 1,
      f"binning 8: preserve keeps {preserve['components_input']} -> {preserve['components_before']} component(s) "
      f"({preserve['binning_kept_thin_walls']} blocks kept by the span rule, {preserve['binning_changed_voxels']} "
      f"voxels changed); majority gives {majority['components_before']}")

# --- independent reader: meshio sees the same counts and volume ----------
try:
    import meshio
    import numpy as np

    def tet_volumes(p, t):
        a, b, c, d = (p[t[:, k]] for k in range(4))
        return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0

    def volume(m):
        total = 0.0
        for block in m.cells:
            t = block.data
            if block.type in ("tetra", "tetra10"):
                total += tet_volumes(m.points, t[:, :4]).sum()
            elif block.type == "hexahedron":
                for tet in ((0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)):
                    total += tet_volumes(m.points, t[:, tet]).sum()
        return total

    for name, report in (("hex.msh", "hex.msh"), ("tet10.vtu", "tet10.vtu"), ("tet.msh", "tet.msh"),
                         ("octree.vtu", "octree.vtu")):
        r = load(report + ".report.json")
        m = meshio.read(os.path.join(work, name))
        cells = sum(len(b.data) for b in m.cells)
        v = volume(m)
        check(len(m.points) == r["nodes"] and cells == r["elements"] and abs(v - r["mesh_volume_mm3"]) <= 1e-6 * v,
              f"meshio reads {name}: {len(m.points)} nodes, {cells} elements ({r['nodes']}, {r['elements']} written), "
              f"volume {v:.6g} mm^3 ({r['mesh_volume_mm3']:.6g})")
except ImportError as e:
    check(False, f"meshio is missing: {e}")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("all mechanics checks passed")
