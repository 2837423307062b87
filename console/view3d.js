// SPDX-License-Identifier: AGPL-3.0-or-later
// The growing specimen in 3D (three.js): the wall surface of the volume so
// far. Each processed section's wall mask (pipeline/masks/NNNN.png) is
// binned in the page to 80 px wide (the browser's downscale averages: the
// wall share of each 16 x 16 px block), the slices are stacked at their
// index (a cut not imaged repeats the slice before it, as in volume.nrrd)
// and surface nets (surface.js) extract the 0.5 level of that volume again
// whenever a section arrives. The newest section's plane is drawn, flagged
// sections' planes are red (and their part of the surface too); drag to
// orbit, wheel to zoom, the slider moves a clipping plane along the stack.
// Shift-drag draws a box's footprint (roi_mesh.js) on the newest plane.
import * as THREE from './vendor/three.module.js';
import { fileUrl } from './api.js';
import { flagged } from './gallery.js';
import { surfaceNets } from './surface.js';

export const BIN_W = 80;
// 15 µm sections over 16 px x 0.47 µm = 7.52 µm per binned pixel: about 2.
export const Z_PER_SECTION = 2;
const WOOD = new THREE.Color(0xd9b48f);
const RED = new THREE.Color(0xd02030);

// At most about VOXELS voxels go into the surface (about as many triangles
// come out), so that orbiting stays fluid: a long stack is averaged over f x f
// binned pixels in the plane and g sections along it, keeping the voxel
// about cubic (a binned pixel is 7.5 µm, a section 15 µm).
const VOXELS = 100000;
export function reduction(w, h, n) {
  for (const f of [1, 2, 4, 8]) {
    const g = Math.max(1, Math.ceil((Math.ceil(w / f) * Math.ceil(h / f) * n) / VOXELS));
    if (g <= 2 * f || f === 8) return { f, g };
  }
  return { f: 8, g: 1 };
}

export class View3d {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setClearColor(0x101418);
    this.renderer.localClippingEnabled = true;
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.AmbientLight(0xffffff, 1.6));
    this.light = new THREE.DirectionalLight(0xffffff, 1.6);
    this.scene.add(this.light);
    this.camera = new THREE.PerspectiveCamera(40, canvas.width / canvas.height, 1, 4000);
    this.clip = new THREE.Plane(new THREE.Vector3(0, 0, -1), 1e6);
    this.material = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide, clippingPlanes: [this.clip] });
    this.surface = null;
    this.planes = new THREE.Group();
    this.scene.add(this.planes);
    this.overlay = new THREE.Group();  // the ROI box and its mesh (roi_mesh.js)
    this.scene.add(this.overlay);
    this.slices = new Map();  // index -> Float32Array (BIN_W x binH wall share)
    this.pending = new Set();
    this.sections = [];
    this.session = null;
    this.binH = 0;
    this.maskSize = null;  // [w, h] of the full-resolution masks
    this.yaw = 0.6;
    this.pitch = 0.5;
    this.distance = 220;
    this.triangles = 0;
    this.clipShare = 1;
    this.onShiftDrag = null;
    this.focus = null;  // a point to orbit about instead of the stack's centre (the ROI mesh's box)
    this.jobs = 0;      // rebuilds asked for; only the newest one's surface is shown
    try {
      this.worker = new Worker(new URL('./surface_worker.js', import.meta.url), { type: 'module' });
    } catch {
      this.worker = null;  // then on the main thread
    }
    this.wire();
    this.draw();
  }

  wire() {
    let drag = null;
    this.canvas.addEventListener('pointerdown', (e) => {
      drag = { x: e.clientX, y: e.clientY, shift: e.shiftKey, start: this.pick(e) };
    });
    window.addEventListener('pointerup', () => { drag = null; });
    window.addEventListener('pointermove', (e) => {
      if (!drag) return;
      if (drag.shift) {
        const p = this.pick(e);
        if (drag.start && p && this.onShiftDrag) this.onShiftDrag(drag.start, p);
        return;
      }
      this.orbit(e.clientX - drag.x, e.clientY - drag.y);
      drag.x = e.clientX;
      drag.y = e.clientY;
    });
    this.canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.zoom(e.deltaY > 0 ? 1.1 : 0.9);
    });
  }

  orbit(dx, dy) {
    this.yaw += dx * 0.01;
    this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + dy * 0.01));
    this.draw();
  }

  zoom(factor) {
    this.distance = Math.max(10, Math.min(1200, this.distance * factor));
    this.draw();
  }

  // The clipping plane: the share of the stack shown, from the first section.
  setClip(share) {
    this.clipShare = share;
    this.clip.constant = (this.depth() + 0.5) * share * Z_PER_SECTION + 0.01;
    this.draw();
  }

  depth() { return this.sections.length ? this.sections[this.sections.length - 1].index + 1 : 0; }

  // The point of the newest section's plane under the pointer, in mask pixels.
  pick(e) {
    if (!this.maskSize) return null;
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const top = new THREE.Plane(new THREE.Vector3(0, 0, 1), -(this.depth() - 1) * Z_PER_SECTION);
    const hit = new THREE.Vector3();
    if (!ray.ray.intersectPlane(top, hit)) return null;
    const s = this.maskSize[0] / BIN_W;
    return [Math.round((hit.x + BIN_W / 2 + 0.5) * s), Math.round((this.binH / 2 - hit.y + 0.5) * s)];
  }

  // A point in mask pixels and sections (a continuous index: section i
  // spans i - 0.5 to i + 0.5) in the scene, where binned pixel i's centre is
  // at i (mask pixels 16i to 16i + 16) and the stack runs along z.
  toScene(px, py, section) {
    const s = BIN_W / this.maskSize[0];
    return new THREE.Vector3(px * s - 0.5 - BIN_W / 2, this.binH / 2 - (py * s - 0.5), section * Z_PER_SECTION);
  }

  reset(session) {
    if (session === this.session) return;
    this.session = session;
    this.slices.clear();
    this.sections = [];
    this.overlay.clear();
    this.rebuild();
  }

  async update(sections) {
    this.sections = sections;
    let grew = false;
    for (const s of sections) {
      if (s.verdict === 'cut_not_imaged' || !s.mask || this.slices.has(s.index) || this.pending.has(s.index)) continue;
      this.pending.add(s.index);
      try {
        this.slices.set(s.index, await this.binned(s));
        grew = true;
      } catch { /* tried again at the next poll */ }
      this.pending.delete(s.index);
    }
    if (grew || sections.length !== this.drawnSections) this.rebuild();
  }

  async binned(s) {
    const img = await createImageBitmap(await (await fetch(await fileUrl(this.session, s.mask))).blob());
    this.maskSize = [img.width, img.height];
    const h = Math.round((img.height * BIN_W) / img.width);
    this.binH = h;
    const c = new OffscreenCanvas(BIN_W, h);
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0, BIN_W, h);
    img.close();
    const data = g.getImageData(0, 0, BIN_W, h).data;
    const out = new Float32Array(BIN_W * h);
    for (let i = 0; i < out.length; ++i) out[i] = data[4 * i] / 255;
    return out;
  }

  // The surface of the whole stack again (surface nets in the worker), and
  // the section planes. Resolves when the newest surface is shown.
  async rebuild() {
    const t0 = performance.now();
    const id = ++this.jobs;
    this.drawnSections = this.sections.length;
    const n = this.depth(), w = BIN_W, h = this.binH;
    if (!this.slices.size || !h) {
      this.show(null, n);
      return;
    }
    const { f, g } = reduction(w, h, n);
    const cw = Math.ceil(w / f), ch = Math.ceil(h / f), cn = Math.ceil(n / g);
    const vol = new Float32Array(cw * ch * cn);
    const share = 1 / (f * f * g);
    let last = null;
    for (let z = Math.min(...this.slices.keys()); z < n; ++z) {
      last = this.slices.get(z) || last;  // a gap (or a mask not yet read) repeats the slice before
      if (!last) continue;
      const base = Math.floor(z / g) * cw * ch;
      for (let y = 0; y < h; ++y)
        for (let x = 0; x < w; ++x) vol[base + Math.floor(y / f) * cw + Math.floor(x / f)] += last[y * w + x] * share;
    }
    const r = await this.nets(id, vol, cw, ch, cn);
    if (id !== this.jobs) return;  // a newer rebuild is on its way
    this.netsMs = r.ms;
    this.reduction = [f, g];
    const { positions } = r;
    const red = new Set(this.sections.filter(flagged).map((s) => s.index));
    const colors = new Float32Array(positions.length);
    for (let i = 0; i < positions.length; i += 3) {
      // Coarse voxel (x, y, z) to the scene: binned pixels centred, y up, z along the stack.
      const z = positions[i + 2] * g + (g - 1) / 2;
      const c = red.has(Math.round(z)) ? RED : WOOD;
      positions[i] = positions[i] * f + (f - 1) / 2 - w / 2;
      positions[i + 1] = h / 2 - (positions[i + 1] * f + (f - 1) / 2);
      positions[i + 2] = z * Z_PER_SECTION;
      colors.set([c.r, c.g, c.b], i);
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    geometry.setIndex(new THREE.BufferAttribute(r.indices, 1));
    geometry.computeVertexNormals();
    this.show(geometry, n);
    this.surfaceMs = performance.now() - t0;
  }

  nets(id, values, nx, ny, nz) {
    if (!this.worker) {
      const t0 = performance.now();
      return Promise.resolve({ ...surfaceNets(values, nx, ny, nz), ms: performance.now() - t0 });
    }
    return new Promise((resolve) => {
      const answer = (e) => {
        if (e.data.id !== id) return;
        this.worker.removeEventListener('message', answer);
        resolve(e.data);
      };
      this.worker.addEventListener('message', answer);
      this.worker.postMessage({ id, values, nx, ny, nz }, [values.buffer]);
    });
  }

  // The new surface (or none) and the planes: the flagged sections' and the newest.
  show(geometry, n) {
    if (this.surface) { this.scene.remove(this.surface); this.surface.geometry.dispose(); this.surface = null; }
    this.planes.clear();
    this.triangles = 0;
    if (geometry) {
      this.surface = new THREE.Mesh(geometry, this.material);
      this.scene.add(this.surface);
      this.triangles = geometry.index.count / 3;
      for (const s of this.sections) if (flagged(s)) this.addPlane(s.index, 0xff3040, 0.18);
      this.addPlane(n - 1, 0x60a0ff, 0.22);
    }
    this.setClip(this.clipShare);
  }

  addPlane(index, color, opacity) {
    const w = BIN_W, h = this.binH || 64;
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(w, h),
      new THREE.MeshBasicMaterial({ color, transparent: true, opacity, side: THREE.DoubleSide, depthWrite: false, clippingPlanes: [this.clip] }));
    const edge = new THREE.LineSegments(new THREE.EdgesGeometry(plane.geometry),
      new THREE.LineBasicMaterial({ color, clippingPlanes: [this.clip] }));
    for (const o of [plane, edge]) { o.position.z = index * Z_PER_SECTION; o.userData.index = index; this.planes.add(o); }
  }

  draw() {
    const target = this.focus ? this.focus.clone() : new THREE.Vector3(0, 0, (this.depth() * Z_PER_SECTION) / 2);
    this.camera.position.set(
      target.x + this.distance * Math.cos(this.pitch) * Math.sin(this.yaw),
      target.y + this.distance * Math.sin(this.pitch),
      target.z + this.distance * Math.cos(this.pitch) * Math.cos(this.yaw));
    this.camera.lookAt(target);
    this.light.position.copy(this.camera.position);
    this.renderer.render(this.scene, this.camera);
  }

  // Frames per second orbiting: `frames` renders, each a step of the yaw
  // and waited for (a pixel read back, which only a finished frame gives).
  benchmark(frames = 120) {
    const gl = this.renderer.getContext();
    const px = new Uint8Array(4);
    const t0 = performance.now();
    for (let i = 0; i < frames; ++i) {
      this.orbit(6, 0);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    }
    return frames / ((performance.now() - t0) / 1000);
  }

  // The wall surface see-through (while a mesh inside it is shown) or solid.
  seeThrough(on) {
    this.material.transparent = on;
    this.material.opacity = on ? 0.25 : 1;
    this.material.depthWrite = !on;
    this.material.needsUpdate = true;
    this.draw();
  }

  stats() {
    return { sections: this.slices.size, triangles: this.triangles, surface_ms: this.surfaceMs, nets_ms: this.netsMs, planes: this.planes.children.length / 2,
      reduction: this.reduction };
  }
}
