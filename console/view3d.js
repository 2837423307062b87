// SPDX-License-Identifier: AGPL-3.0-or-later
// The growing specimen in 3D: each stored section's wall mask, binned to
// 80 px wide in the page, stacked at its index as points (three.js), the
// flagged sections in red. Drag to orbit, wheel to zoom.
import * as THREE from './vendor/three.module.js';
import { fileUrl } from './api.js';
import { flagged } from './gallery.js';

const BIN_W = 80;

export class View3d {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setClearColor(0x101418);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, canvas.width / canvas.height, 1, 2000);
    this.group = new THREE.Group();
    this.scene.add(this.group);
    this.done = new Set();
    this.session = null;
    this.yaw = 0.6;
    this.pitch = 0.5;
    this.distance = 220;
    this.points = 0;
    this.wire();
    this.draw();
  }

  wire() {
    let drag = null;
    this.canvas.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; });
    window.addEventListener('pointerup', () => { drag = null; });
    window.addEventListener('pointermove', (e) => {
      if (!drag) return;
      this.yaw += (e.clientX - drag[0]) * 0.01;
      this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      this.draw();
    });
    this.canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.distance = Math.max(40, Math.min(1200, this.distance * (e.deltaY > 0 ? 1.1 : 0.9)));
      this.draw();
    });
  }

  reset(session) {
    if (session === this.session) return;
    this.session = session;
    this.done.clear();
    this.group.clear();
    this.points = 0;
    this.draw();
  }

  async update(sections) {
    for (const s of sections) {
      if (s.verdict === 'cut_not_imaged' || !s.mask || this.done.has(s.index)) continue;
      this.done.add(s.index);
      try {
        this.add(s, await this.wallPoints(s));
      } catch {
        this.done.delete(s.index);  // tried again at the next poll
      }
    }
  }

  async wallPoints(s) {
    const img = await createImageBitmap(await (await fetch(await fileUrl(this.session, s.mask))).blob());
    const h = Math.round((img.height * BIN_W) / img.width);
    const c = new OffscreenCanvas(BIN_W, h);
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0, BIN_W, h);
    img.close();
    const data = g.getImageData(0, 0, BIN_W, h).data;
    const xyz = [];
    for (let y = 0; y < h; ++y)
      for (let x = 0; x < BIN_W; ++x)
        if (data[4 * (y * BIN_W + x)] > 127) xyz.push(x - BIN_W / 2, h / 2 - y, 0);
    return xyz;
  }

  add(s, xyz) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(xyz, 3));
    const material = new THREE.PointsMaterial({ size: 1.5, color: flagged(s) ? 0xd02030 : 0xd9b48f });
    const points = new THREE.Points(geometry, material);
    points.position.z = s.index * 2;  // 15 µm sections at 16 µm per binned pixel: about 1:1; drawn 2x for depth
    points.userData.index = s.index;
    this.group.add(points);
    this.points += xyz.length / 3;
    this.draw();
  }

  draw() {
    const depth = Math.max(...[...this.done].map((i) => i * 2), 0);
    const target = new THREE.Vector3(0, 0, depth / 2);
    this.camera.position.set(
      target.x + this.distance * Math.cos(this.pitch) * Math.sin(this.yaw),
      target.y + this.distance * Math.sin(this.pitch),
      target.z + this.distance * Math.cos(this.pitch) * Math.cos(this.yaw));
    this.camera.lookAt(target);
    this.renderer.render(this.scene, this.camera);
  }
}
