// SPDX-License-Identifier: AGPL-3.0-or-later
// The box of interest in the 3D view and its mesh: the box is set in the
// fields (mask pixels and section indices) or drawn with shift-drag on the
// newest section's plane; "Mesh the box" posts it to
// POST /v1/sessions/<id>/mesh (type and binning as `wood3d mesh` takes
// them), follows GET .../mesh until the job is done, then draws the mesh's
// boundary (read from its Gmsh .msh) in the same view with its quality
// report and a download link per export format.
import * as THREE from './vendor/three.module.js';
import { getJson, post, fileUrl } from './api.js';

const $ = (id) => document.getElementById(id);
const FIELDS = ['roi-x', 'roi-y', 'roi-w', 'roi-h', 'roi-first', 'roi-last'];
// Faces of Gmsh's hexahedron (type 5) and tetrahedra (4; 11 by its corners).
const FACES = {
  5: [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]],
  4: [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
  11: [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
};

// Gmsh 4.1 ASCII: the nodes, and the faces that belong to one element only.
export function mshBoundary(text) {
  const lines = text.split('\n');
  let i = 0;
  const nodes = new Map();
  const faces = new Map();
  const seek = (tag) => { while (i < lines.length && lines[i].trim() !== tag) ++i; ++i; };
  seek('$Nodes');
  const [blocks] = lines[i++].trim().split(/\s+/).map(Number);
  for (let b = 0; b < blocks; ++b) {
    const n = Number(lines[i++].trim().split(/\s+/)[3]);
    const tags = lines.slice(i, i + n).map(Number);
    i += n;
    for (let k = 0; k < n; ++k) nodes.set(tags[k], lines[i + k].trim().split(/\s+/).map(Number));
    i += n;
  }
  seek('$Elements');
  const [eblocks, count] = lines[i++].trim().split(/\s+/).map(Number);
  for (let b = 0; b < eblocks; ++b) {
    const [, , type, n] = lines[i++].trim().split(/\s+/).map(Number);
    for (let k = 0; k < n; ++k) {
      const e = lines[i++].trim().split(/\s+/).map(Number).slice(1);
      for (const f of FACES[type] || []) {
        const ids = f.map((j) => e[j]);
        const key = [...ids].sort((a, b2) => a - b2).join(',');
        if (faces.has(key)) faces.delete(key); else faces.set(key, ids);
      }
    }
  }
  return { nodes, faces: [...faces.values()], elements: count };
}

export class RoiMesh {
  constructor(view) {
    this.view = view;
    this.session = null;
    this.box = null;
    this.mesh = null;
    this.job = null;
    view.onShiftDrag = (a, b) => this.setFootprint(a, b);
    for (const id of FIELDS) $(id).addEventListener('change', () => this.drawBox());
    $('mesh-button').addEventListener('click', () => this.start());
    $('roi-form').addEventListener('submit', (ev) => ev.preventDefault());
    $('clip').addEventListener('input', () => view.setClip(Number($('clip').value) / 100));
  }

  reset(session) {
    if (session === this.session) return;
    this.session = session;
    this.job = null;
    this.mesh = null;
    this.view.focus = null;
    this.view.seeThrough(false);
    $('mesh-state').textContent = '';
    $('mesh-report').textContent = '';
    $('mesh-links').replaceChildren();
  }

  roi() { return FIELDS.map((id) => Number($(id).value)); }

  setFootprint(a, b) {
    const [mw, mh] = this.view.maskSize;
    const x0 = Math.max(0, Math.min(a[0], b[0])), y0 = Math.max(0, Math.min(a[1], b[1]));
    const x1 = Math.min(mw, Math.max(a[0], b[0])), y1 = Math.min(mh, Math.max(a[1], b[1]));
    if (x1 <= x0 || y1 <= y0) return;
    [$('roi-x').value, $('roi-y').value, $('roi-w').value, $('roi-h').value] = [x0, y0, x1 - x0, y1 - y0];
    if (!$('roi-last').value) $('roi-last').value = this.view.depth() - 1;
    this.drawBox();
  }

  // The box in the scene: mask pixels and section indices to scene units.
  drawBox() {
    const [x, y, w, h, first, last] = this.roi();
    if (this.box) this.view.overlay.remove(this.box);
    this.box = null;
    if (!this.view.maskSize || !(w > 0 && h > 0)) return this.view.draw();
    const z0 = (first || 0) - 0.5, z1 = (last || this.view.depth() - 1) + 0.5;
    const box = new THREE.Box3().setFromPoints([this.view.toScene(x, y, z0), this.view.toScene(x + w, y + h, z1)]);
    this.box = new THREE.Box3Helper(box, 0xffe040);
    this.view.overlay.add(this.box);
    this.view.draw();
  }

  async start() {
    const [x, y, w, h, first, last] = this.roi();
    const body = { roi: [x, y, w, h], type: $('mesh-type').value, bin: Number($('mesh-bin').value) };
    if ($('roi-first').value !== '' || $('roi-last').value !== '') body.sections = [first, last];
    this.times = { click: performance.now() };
    $('mesh-state').textContent = 'meshing…';
    $('mesh-state').classList.remove('error');
    try {
      const job = await post(`/v1/sessions/${encodeURIComponent(this.session)}/mesh`, body);
      this.job = job.job;
      this.follow();
    } catch (e) {
      this.fail(e.message);
    }
  }

  fail(message) {
    $('mesh-state').textContent = message;
    $('mesh-state').classList.add('error');
  }

  async follow() {
    const j = await getJson(`/v1/sessions/${encodeURIComponent(this.session)}/mesh`).catch((e) => ({ state: 'failed', error: e.message }));
    if (j.state === 'running') { setTimeout(() => this.follow(), 300); return; }
    if (j.state === 'failed') return this.fail(`mesh ${j.job || ''}: ${j.error}`);
    if (j.state === 'done') {
      this.times.done = performance.now();
      await this.show(j);
    }
  }

  async show(j) {
    const r = j.report || {};
    const q = (r.quality && r.quality.scaled_jacobian) || {};
    $('mesh-state').textContent = `mesh ${j.job}: ${j.request.type}, bin ${j.request.bin}, ${j.seconds.toFixed(1)} s`;
    $('mesh-report').textContent = `${r.elements} elements, ${r.nodes} nodes, components ${r.components_before} → ${r.components_after}` +
      `, mesh volume ${Number(r.mesh_volume_mm3).toPrecision(3)} mm³` + (q.min !== undefined ? `, scaled Jacobian ≥ ${Number(q.min).toFixed(2)}` : '');
    $('mesh-report').dataset.elements = r.elements;
    const links = [];
    for (const [format, rel] of Object.entries(j.files)) links.push(this.link(format, rel));
    links.push(this.link('report', j.report_file));
    $('mesh-links').replaceChildren(...links);
    const text = await (await fetch(await fileUrl(this.session, j.files.msh))).text();
    this.times.fetched = performance.now();
    this.draw(mshBoundary(text), j.request);
    this.times.drawn = performance.now();
  }

  // A download link: the file is fetched with the token when clicked.
  link(name, rel) {
    const a = document.createElement('a');
    a.textContent = name;
    a.href = '#';
    a.dataset.path = rel;
    a.addEventListener('click', async (ev) => {
      ev.preventDefault();
      const d = document.createElement('a');
      d.href = await fileUrl(this.session, rel);
      d.download = rel.split('/').pop();
      d.click();
    });
    return a;
  }

  // The mesh's boundary in the scene: mm from the box's corner to scene units.
  draw({ nodes, faces }, req) {
    if (this.mesh) this.view.overlay.remove(this.mesh);
    const px = 1000 / 0.47;  // mm to mask pixels (the pipeline's spacing, 0.47 µm)
    const sec = 1000 / 15;   // mm to sections (15 µm)
    const pos = [];
    const edges = [];
    for (const f of faces) {
      const p = f.map((id) => {
        const [x, y, z] = nodes.get(id);
        return this.view.toScene(req.roi[0] + x * px, req.roi[1] + y * px, req.sections[0] - 0.5 + z * sec).toArray();
      });
      for (let k = 1; k + 1 < p.length; ++k) pos.push(...p[0], ...p[k], ...p[k + 1]);
      for (let k = 0; k < p.length; ++k) edges.push(...p[k], ...p[(k + 1) % p.length]);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
    g.computeVertexNormals();
    this.mesh = new THREE.Mesh(g, new THREE.MeshLambertMaterial({ color: 0x30c0a0, side: THREE.DoubleSide, clippingPlanes: [this.view.clip],
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
    const lines = new THREE.BufferGeometry();
    lines.setAttribute('position', new THREE.Float32BufferAttribute(edges, 3));
    this.mesh.add(new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: 0x0a4a3a, clippingPlanes: [this.view.clip] })));
    this.view.overlay.add(this.mesh);
    this.faces = faces.length;
    // Orbit about the mesh, close enough to see its elements, through the wall surface.
    g.computeBoundingSphere();
    this.view.focus = g.boundingSphere.center.clone();
    this.view.distance = Math.max(20, 3.5 * g.boundingSphere.radius);
    this.view.seeThrough(true);
    this.view.draw();
  }

  // The job's faces and, in ms from the click: the job seen done, its .msh fetched, the mesh drawn.
  stats() {
    const t = this.times || {};
    const since = (k) => (t[k] === undefined ? null : t[k] - t.click);
    return { job: this.job, faces: this.faces || 0, done_ms: since('done'), fetched_ms: since('fetched'), drawn_ms: since('drawn') };
  }
}
