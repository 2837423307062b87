#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Reads wood3d's mesh exports back with readers that share no code with
the writers, and compares them with NAME.expected.json (written by
mesh_export_tool from the in-memory mesh):

  .inp  meshio (every .inp has one *NODE block, streamed or not), the small
        reader below, and
        ccx: a uniaxial compression with nu = 0 whose reaction force is
        E * strain * area exactly for any conforming or correctly tied mesh
  .msh  meshio, and gmsh itself (-check, and its own conversion to VTK)
  .vtu  meshio: points, cells, material, the point field, the field data
  .cdb  the fixed-column reader below (NBLOCK/EBLOCK per their format lines)

Every file's node count, element count and volume (total and per material)
must match; for 10-node tetrahedra every edge node must sit at the middle
of its edge in the reader's own order. Usage: check_exports.py DIR
"""
import json
import os
import re
import subprocess
import sys
import tempfile

import meshio
import numpy as np

FAILURES = []
CHECKS = 0
QUIET = False  # while the blind-spot checks feed broken files on purpose


def check(ok, what):
    global CHECKS
    CHECKS += 1
    if not ok:
        FAILURES.append(what)
        if not QUIET:
            print("FAIL:", what)


def close(a, b, rel=1e-9):
    return abs(a - b) <= rel * max(1.0, abs(b))


def tet_vol(p, q, r, s):
    return np.einsum("ij,ij->i", q - p, np.cross(r - p, s - p)) / 6.0


# VTK / meshio / Abaqus hex order; six tetrahedra around the 1-7 diagonal
# (the writer's own volume uses the 0-6 diagonal).
HEX_TETS = [(1, 2, 3, 7), (1, 3, 0, 7), (1, 0, 4, 7), (1, 4, 5, 7), (1, 5, 6, 7), (1, 6, 2, 7)]


def volumes(points, kind, cells):
    cells = np.asarray(cells)
    if kind == "hexahedron":
        return sum(tet_vol(*(points[cells[:, i]] for i in t)) for t in HEX_TETS)
    return tet_vol(*(points[cells[:, i]] for i in range(4)))


# meshio (VTK) order of the tetra10 edge nodes.
TET10_EDGES = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]


def check_midpoints(points, cells, label):
    cells = np.asarray(cells)
    worst = 0.0
    for k, (a, b) in enumerate(TET10_EDGES):
        mid = 0.5 * (points[cells[:, a]] + points[cells[:, b]])
        worst = max(worst, float(np.abs(points[cells[:, 4 + k]] - mid).max()))
    check(worst < 1e-12, f"{label}: tetra10 edge nodes off their edge midpoints by {worst}")


def check_mesh(label, points, blocks, exp, per_material=None):
    """blocks: [(kind, cells)]; per_material: {1: volume, 2: volume} as read."""
    n_el = sum(len(c) for _, c in blocks)
    check(len(points) == exp["nodes"], f"{label}: {len(points)} nodes, expected {exp['nodes']}")
    check(n_el == exp["elements"], f"{label}: {n_el} elements, expected {exp['elements']}")
    vol = sum(float(volumes(points, k, c).sum()) for k, c in blocks)
    check(close(vol, exp["volume"]), f"{label}: volume {vol}, expected {exp['volume']}")
    want = {"hex8": "hexahedron", "tet4": "tetra", "tet10": "tetra10"}[exp["type"]]
    check(all(k == want for k, _ in blocks), f"{label}: cell kinds {[k for k, _ in blocks]}, expected {want}")
    for k, c in blocks:
        if k == "tetra10":
            check_midpoints(points, c, label)
    if per_material is not None:
        for m, key in ((1, "volume_wall"), (2, "volume_lumen")):
            got = per_material.get(m, 0.0)
            check(close(got, exp[key]), f"{label}: material {m} volume {got}, expected {exp[key]}")


def per_material_from_cell_data(mesh, name):
    out = {}
    for block, mats in zip(mesh.cells, mesh.cell_data[name]):
        v = volumes(mesh.points, block.type, block.data)
        for m in np.unique(mats):
            out[int(m)] = out.get(int(m), 0.0) + float(v[mats == m].sum())
    return out


def read_inp_nodes(path):
    """Every *NODE block of an .inp (meshio 5.0 keeps only the last one)."""
    nodes = {}
    inside = False
    with open(path) as f:
        for line in f:
            if line.startswith("**"):
                continue
            if line.startswith("*"):
                inside = line.upper().startswith("*NODE") and not line.upper().startswith("*NODE PRINT")
                continue
            if inside and line.strip():
                f_ = line.split(",")
                nodes[int(f_[0])] = [float(x) for x in f_[1:4]]
    return nodes


def read_inp_elements(path):
    elements = []
    kind = None
    with open(path) as f:
        for line in f:
            if line.startswith("**"):
                continue
            if line.startswith("*"):
                m = re.match(r"\*ELEMENT,\s*TYPE=(\w+)", line.upper())
                kind = m.group(1) if m else None
                continue
            if kind and line.strip():
                ids = [int(x) for x in line.split(",")]
                elements.append((kind, ids[0], ids[1:]))
    return elements


def generate_runs(path):
    """Data lines of each *ELSET, ..., GENERATE block: meshio 5.0 reads one."""
    runs, current = {}, None
    with open(path) as f:
        for line in f:
            if line.startswith("**"):
                continue
            if line.startswith("*"):
                m = re.match(r"\*ELSET,\s*ELSET=(\w+),\s*GENERATE", line.upper())
                current = m.group(1) if m else None
                continue
            if current and line.strip():
                runs[current] = runs.get(current, 0) + 1
    return runs


def check_inp_meshio(path, exp, label):
    m = meshio.read(path, file_format="abaqus")
    blocks = [(b.type, b.data) for b in m.cells]
    # A material in several runs (a streamed mesh alternating by layer) is
    # several *ELSET keywords, of which meshio keeps the last; nodes,
    # elements and volume it reads whole.
    runs = generate_runs(path)
    per = None if max(runs.get("WALL", 1), runs.get("LUMEN", 1)) > 1 else {}
    for name, mat in (("WALL", 1), ("LUMEN", 2)):
        for b, idx in zip(m.cells, m.cell_sets.get(name, []) if per is not None else []):
            per[mat] = per.get(mat, 0.0) + float(volumes(m.points, b.type, b.data[idx]).sum())
    check_mesh(label, m.points, blocks, exp, per)


def check_inp_own(path, exp, label):
    nodes = read_inp_nodes(path)
    ids = sorted(nodes)
    check(ids == list(range(1, len(ids) + 1)), f"{label}: node ids not 1..n")
    points = np.array([nodes[i] for i in ids])
    kinds = {"C3D8": "hexahedron", "C3D8I": "hexahedron", "C3D4": "tetra", "C3D10": "tetra10"}
    els = read_inp_elements(path)
    by_kind = {}
    for k, _, conn in els:
        by_kind.setdefault(kinds[k], []).append([c - 1 for c in conn])
    check_mesh(label, points, [(k, np.array(c)) for k, c in by_kind.items()], exp)


def check_msh(path, exp, label, gmsh):
    m = meshio.read(path)
    blocks = [(b.type, b.data) for b in m.cells]
    check_mesh(label + " (meshio)", m.points, blocks, exp, per_material_from_cell_data(m, "gmsh:physical"))
    check(sorted(m.field_data) == sorted(["WALL", "LUMEN"] if exp["volume_lumen"] else ["WALL"]),
          f"{label}: physical names {sorted(m.field_data)}")
    r = subprocess.run([gmsh, "-check", path], capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    check(r.returncode == 0 and "Error" not in out, f"{label}: gmsh -check failed ({r.returncode}): {out[-500:]}")
    with tempfile.TemporaryDirectory() as tmp:
        vtk = os.path.join(tmp, "g.vtk")
        r = subprocess.run([gmsh, path, "-0", "-format", "vtk", "-o", vtk], capture_output=True, text=True,
                           timeout=120)
        out = r.stdout + r.stderr
        check(r.returncode == 0 and "Error" not in out and os.path.exists(vtk),
              f"{label}: gmsh could not convert it: {out[-500:]}")
        if os.path.exists(vtk):
            g = meshio.read(vtk)
            # gmsh writes its VTK in VTK order: its own reading of our node order.
            check_mesh(label + " (gmsh -> vtk)", g.points, [(b.type, b.data) for b in g.cells], exp)


def check_vtu(path, exp, label, name):
    m = meshio.read(path)
    check_mesh(label, m.points, [(b.type, b.data) for b in m.cells], exp, per_material_from_cell_data(m, "material"))
    u = m.point_data.get("displacement")
    check(u is not None and np.allclose(u, 0.01 * m.points, rtol=0, atol=1e-15),
          f"{label}: point field 'displacement' missing or wrong")
    text = lambda key: bytes(np.asarray(m.field_data.get(key, []), dtype=np.uint8)).decode()
    check(text("units") == "mm", f"{label}: field data units = {text('units')!r}")
    check(text("fixture") == name, f"{label}: field data fixture = {text('fixture')!r}")
    with open(path) as f:
        check('NumberOfCells' in f.read(), f"{label}: not a VTK XML file")


def fortran_widths(fmt):
    """'(3i9,6e21.13e3)' -> [9, 9, 9, 21, 21, 21, 21, 21, 21]."""
    widths = []
    for rep, _kind, w in re.findall(r"(\d*)([ie])(\d+)", fmt.lower()):
        widths += [int(w)] * int(rep or 1)
    return widths


def split_fixed(line, widths):
    out, pos = [], 0
    for w in widths:
        field = line[pos:pos + w]
        if not field.strip():
            break
        out.append(field)
        pos += w
    return out


def check_cdb(path, exp, label):
    with open(path) as f:
        lines = f.read().split("\n")
    nodes, elements, ce = {}, [], 0
    i = 0
    ets = {}
    while i < len(lines):
        line = lines[i]
        if line.startswith("ET,"):
            _, n, kind = line.split(",")
            ets[int(n)] = int(kind)
        elif line.startswith("NBLOCK"):
            widths = fortran_widths(lines[i + 1])
            i += 2
            while not lines[i].startswith("N,R5.3,LOC"):
                f_ = split_fixed(lines[i], widths)
                nodes[int(f_[0])] = [float(x.replace("E", "e")) for x in f_[3:6]]
                i += 1
        elif line.startswith("EBLOCK"):
            widths = fortran_widths(lines[i + 1])
            i += 2
            while lines[i].strip() != "-1":
                f_ = [int(x) for x in split_fixed(lines[i], widths)]
                count = f_[8]
                conn = f_[11:]
                while len(conn) < count:  # continuation line
                    i += 1
                    conn += [int(x) for x in split_fixed(lines[i], widths)]
                elements.append((f_[0], ets[f_[1]], conn))
                i += 1
        elif line.startswith("CE,NEXT"):
            ce += 1
        i += 1
    ids = sorted(nodes)
    check(ids == list(range(1, len(ids) + 1)), f"{label}: node ids not 1..n")
    points = np.array([nodes[k] for k in ids])
    blocks, per = {}, {}
    for mat, et, conn in elements:
        if et == 185 and conn[2] == conn[3] and conn[4] == conn[7]:
            kind, c = "tetra", [conn[0], conn[1], conn[2], conn[4]]  # degenerate SOLID185
        elif et == 185:
            kind, c = "hexahedron", conn
        else:
            kind, c = "tetra10", conn
            check(et == 187 and len(conn) == 10, f"{label}: element type {et} with {len(conn)} nodes")
        c = np.array([c]) - 1
        blocks.setdefault(kind, []).append(c[0])
        per[mat] = per.get(mat, 0.0) + float(volumes(points, kind, c).sum())
    check_mesh(label, points, [(k, np.array(v)) for k, v in blocks.items()], exp, per)
    check(ce == 3 * exp["ties"], f"{label}: {ce} constraint equations, expected {3 * exp['ties']}")


E, STRAIN = 1000.0, 0.01


def check_ccx(path, exp, label, ccx):
    """Uniaxial compression along z with nu = 0: the reaction on the bottom
    is E * strain * area exactly, whatever the (correct) mesh."""
    nodes = read_inp_nodes(path)
    pts = np.array(list(nodes.values()))
    ids = np.array(list(nodes.keys()))
    zmin, zmax = pts[:, 2].min(), pts[:, 2].max()
    area = (pts[:, 0].max() - pts[:, 0].min()) * (pts[:, 1].max() - pts[:, 1].min())
    bottom = ids[np.isclose(pts[:, 2], zmin)]
    top = ids[np.isclose(pts[:, 2], zmax)]
    with open(path) as f:
        mesh_text = f.read()
    orient = ", ORIENTATION=ORI_WOOD" if exp["orientation"] else ""
    sets = [s for s in ("WALL", "LUMEN") if f"ELSET={s}," in mesh_text]
    deck = [mesh_text]
    for name, members in (("BOTTOM", bottom), ("TOP", top)):
        deck.append(f"*NSET, NSET={name}")
        deck += [", ".join(str(x) for x in members[k:k + 8]) for k in range(0, len(members), 8)]
    deck.append("*MATERIAL, NAME=WOOD\n*ELASTIC\n%g, 0.\n" % E)
    deck += [f"*SOLID SECTION, ELSET={s}, MATERIAL=WOOD{orient}" for s in sets]
    height = zmax - zmin
    deck.append("*STEP\n*STATIC\n*BOUNDARY\nBOTTOM, 1, 3\nTOP, 1, 2\nTOP, 3, 3, %r" % (-STRAIN * height))
    deck.append("*NODE PRINT, NSET=BOTTOM, TOTALS=ONLY\nRF\n*END STEP\n")
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "job.inp"), "w") as f:
            f.write("\n".join(deck))
        r = subprocess.run([ccx, "-i", "job"], cwd=tmp, capture_output=True, text=True, timeout=300)
        out = r.stdout + r.stderr
        bad = [l for l in out.splitlines() if re.search(r"error|warning|distort|negative jacobian", l, re.I)]
        check(r.returncode == 0 and not bad, f"{label}: ccx exit {r.returncode}, {bad[:5]} {out[-300:] if r.returncode else ''}")
        dat = os.path.join(tmp, "job.dat")
        force = None
        if os.path.exists(dat):
            with open(dat) as f:
                text = f.read()
            m = re.search(r"total force.*?\n\s*\n\s*(\S+)\s+(\S+)\s+(\S+)", text)
            if m:
                force = [float(x) for x in m.groups()]
        want = E * STRAIN * area
        check(force is not None and close(force[2], want, 1e-6),
              f"{label}: ccx reaction force {force}, expected fz = {want}")
        if force is not None:
            print(f"  {label}: ccx reaction fz = {force[2]:.9g} N (expected {want:.9g} N)")


def read_inp_equations(path):
    """[(n_terms, [(node, dof, coefficient), ...])] from every *EQUATION."""
    eqs, state, pending = [], None, None
    with open(path) as f:
        for line in f:
            if line.startswith("**"):
                continue
            if line.startswith("*"):
                state = "count" if line.upper().startswith("*EQUATION") else None
                continue
            if state is None or not line.strip():
                continue
            fields = [x for x in line.replace(",", " ").split()]
            if state == "count":
                pending = (int(fields[0]), [])
                eqs.append(pending)
                state = "terms"
                continue
            for k in range(0, len(fields), 3):
                pending[1].append((int(fields[k]), int(fields[k + 1]), float(fields[k + 2])))
            if len(pending[1]) >= pending[0]:
                state = "count"
    return eqs


def check_ccx_ties(path, exp, label, ccx, strip_ties=False):
    """A non-uniform displacement of the top face: ccx's displacements must
    satisfy every *EQUATION of the file (u_dep = sum w u_ind), which they
    would not if the hanging nodes were left free."""
    nodes = read_inp_nodes(path)
    eqs = read_inp_equations(path)
    check(len(eqs) == 3 * exp["ties"], f"{label}: {len(eqs)} equations, expected {3 * exp['ties']}")
    check(all(n == len(t) for n, t in eqs), f"{label}: an equation's term count is wrong")
    pts = np.array(list(nodes.values()))
    ids = list(nodes.keys())
    zmin, zmax = pts[:, 2].min(), pts[:, 2].max()
    with open(path) as f:
        mesh_text = f.read()
    if strip_ties:
        mesh_text = re.sub(r"\*EQUATION\n(?:[^*].*\n)*", "", mesh_text)
    deck = [mesh_text, "*MATERIAL, NAME=WOOD\n*ELASTIC\n%g, 0.3" % E]
    deck += [f"*SOLID SECTION, ELSET={s}, MATERIAL=WOOD" for s in ("WALL", "LUMEN") if f"ELSET={s}," in mesh_text]
    deck.append("*STEP\n*STATIC\n*BOUNDARY")
    for i, p in zip(ids, pts):
        if np.isclose(p[2], zmin):
            deck.append(f"{i}, 1, 3")
        elif np.isclose(p[2], zmax):
            deck += [f"{i}, 1, 1, {0.02 * p[1]!r}", f"{i}, 2, 2, {0.01 * p[0] * p[0]!r}",
                     f"{i}, 3, 3, {-0.01 * (1 + p[0] * p[1])!r}"]
    deck.append("*NODE PRINT, NSET=NALL\nU\n*END STEP\n")
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "job.inp"), "w") as f:
            f.write("\n".join(deck))
        r = subprocess.run([ccx, "-i", "job"], cwd=tmp, capture_output=True, text=True, timeout=300)
        check(r.returncode == 0, f"{label}: ccx exit {r.returncode}")
        u = {}
        dat = os.path.join(tmp, "job.dat")
        if os.path.exists(dat):
            with open(dat) as f:
                for line in f:
                    fields = line.split()
                    if len(fields) == 4 and fields[0].isdigit():
                        u[int(fields[0])] = [float(x) for x in fields[1:]]
        check(len(u) == len(nodes), f"{label}: ccx printed {len(u)} displacements for {len(nodes)} nodes")
        worst = 0.0
        for _, terms in eqs:
            if all(n in u for n, _, _ in terms):
                worst = max(worst, abs(sum(c * u[n][d - 1] for n, d, c in terms)))
        return worst


def blind_spots(d, gmsh, ccx):
    """The checks above must be able to fail: feed them broken copies."""
    global FAILURES, QUIET
    with open(os.path.join(d, "hex_block.expected.json")) as f:
        exp = json.load(f)
    with tempfile.TemporaryDirectory() as tmp:
        # An element numbered inside out (top face first): ccx must complain.
        with open(os.path.join(d, "hex_block.inp")) as f:
            text = f.read()
        m = re.search(r"^1, (\d+), (\d+), (\d+), (\d+), (\d+), (\d+), (\d+), (\d+)$", text, re.M)
        n = m.groups()
        flipped = text.replace(m.group(0), "1, " + ", ".join(n[4:] + n[:4]))
        bad_inp = os.path.join(tmp, "inverted.inp")
        with open(bad_inp, "w") as f:
            f.write(flipped)
        saved, FAILURES, QUIET = FAILURES, [], True
        check_ccx(bad_inp, exp, "inverted.inp (expected to fail)", ccx)
        caught, FAILURES, QUIET = FAILURES, saved, False
        caught_ccx = any("ccx exit" in f for f in caught)
        check(caught_ccx, "the ccx check did not notice an inverted element")
        # A .msh whose last element names a node that does not exist.
        with open(os.path.join(d, "hex_block.msh")) as f:
            text = f.read()
        end = text.index("$EndElements")
        last = text.rindex("\n", 0, end - 1) + 1
        fields = text[last:end].split()
        fields[-1] = "999"
        bad_msh = os.path.join(tmp, "bad.msh")
        with open(bad_msh, "w") as f:
            f.write(text[:last] + " ".join(fields) + "\n" + text[end:])
        r = subprocess.run([gmsh, "-check", bad_msh], capture_output=True, text=True, timeout=120)
        check(r.returncode != 0, "gmsh -check accepted an element naming node 999")
    print("  the ccx and gmsh checks fail on broken copies, as they should")


def main():
    d = sys.argv[1]
    gmsh, ccx = sys.argv[2], sys.argv[3]
    blind_spots(d, gmsh, ccx)
    names = sorted(f[:-len(".expected.json")] for f in os.listdir(d) if f.endswith(".expected.json"))
    check(len(names) >= 7, f"only {len(names)} fixtures in {d}")
    for name in names:
        with open(os.path.join(d, name + ".expected.json")) as f:
            exp = json.load(f)
        base = os.path.join(d, name)
        inp = base + ".inp"
        with open(inp) as f:
            node_blocks = sum(1 for line in f if line.startswith("*NODE"))
        # One *NODE block, streamed or not: meshio (and PyVista) read no other.
        check(node_blocks == 1, f"{name}.inp: {node_blocks} *NODE blocks (meshio keeps only the last)")
        check_inp_meshio(inp, exp, name + ".inp (meshio)")
        check_inp_own(inp, exp, name + ".inp (own reader)")
        check_ccx(inp, exp, name + ".inp", ccx)
        if exp["ties"]:
            worst = check_ccx_ties(inp, exp, name + ".inp (ties)", ccx)
            # ccx prints displacements to 7 digits (about 1e-8 mm here).
            check(worst < 1e-7, f"{name}.inp: ccx displacements break a tie by {worst}")
            print(f"  {name}.inp: largest tie residual in ccx's displacements {worst:.3g} mm")
            # The same load without the ties moves the hanging nodes off the
            # coarse face: the check above can tell.
            free = check_ccx_ties(inp, exp, name + ".inp (ties removed)", ccx, strip_ties=True)
            check(free > 1e-6, f"{name}.inp: without ties the residual is only {free}: the tie check is blind")
            print(f"  {name}.inp: the same without the ties: residual {free:.3g} mm")
        if os.path.exists(base + ".msh"):
            check_msh(base + ".msh", exp, name + ".msh", gmsh)
        if os.path.exists(base + ".vtu"):
            check_vtu(base + ".vtu", exp, name + ".vtu", name)
        if os.path.exists(base + ".cdb"):
            check_cdb(base + ".cdb", exp, name + ".cdb")
    print(f"{CHECKS} checks, {len(FAILURES)} failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
