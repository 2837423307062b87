// SPDX-License-Identifier: AGPL-3.0-or-later
// The live viewfinder: GET /v1/preview/stream.mjpg read with fetch (an
// <img> cannot send the bearer header), split into its JPEG parts, drawn on
// a canvas, with a focus measure (variance of the Laplacian of the grey
// image, and its maximum for this slide), a per-channel histogram and the
// share of clipped pixels (a channel at the white point).
import { token, fileUrl } from './api.js';
import { drawInSection } from './registration.js';

const BOUNDARY = '--wood3dframe';
const enc = new TextEncoder();
const dec = new TextDecoder();

function indexOf(buf, pat, from = 0) {
  outer: for (let i = from; i <= buf.length - pat.length; ++i) {
    for (let j = 0; j < pat.length; ++j) if (buf[i + j] !== pat[j]) continue outer;
    return i;
  }
  return -1;
}

// Variance of the 4-neighbour Laplacian of the grey image.
export function focusMeasure(grey, w, h) {
  let sum = 0, sum2 = 0, n = 0;
  for (let y = 1; y < h - 1; ++y)
    for (let x = 1; x < w - 1; ++x) {
      const i = y * w + x;
      const l = grey[i - 1] + grey[i + 1] + grey[i - w] + grey[i + w] - 4 * grey[i];
      sum += l; sum2 += l * l; ++n;
    }
  const mean = sum / n;
  return sum2 / n - mean * mean;
}

export class Viewfinder {
  constructor(canvas, histogram, facts) {
    this.canvas = canvas;
    this.histogram = histogram;
    this.facts = facts;
    this.abort = null;
    this.stats = { frames: 0, first_ms: 0, last_ms: 0, focus: 0, focus_max: 0, clipped: 0, seq: 0, latencies: [] };
    this.slide = -1;
  }

  // The ghost: the last imaged section's wall mask (reference frame) in that
  // section's own pixels, i.e. where its walls lay under the objective, at
  // the viewfinder's scale, magenta and half transparent. The operator lays
  // the next slide so that its walls fall on the ghost's.
  async setGhost(session, last) {
    const key = last ? `${session}/${last.index}` : null;
    if (key === this.ghostKey) return;
    this.ghostKey = key;
    this.ghost = null;
    if (!last || !last.to_reference) return;
    const url = await fileUrl(session, last.mask);
    const mask = await new Promise((ok, bad) => { const i = new Image(); i.onload = () => ok(i); i.onerror = bad; i.src = url; });
    URL.revokeObjectURL(url);
    const w = this.canvas.width, k = w / mask.width, h = Math.round(mask.height * k);
    const c = new OffscreenCanvas(w, h);
    const g = c.getContext('2d', { willReadFrequently: true });
    drawInSection(g, mask, last.to_reference, k);
    const d = g.getImageData(0, 0, w, h);
    for (let i = 0; i < d.data.length; i += 4) {
      const wall = d.data[i] > 127;
      d.data[i] = 255; d.data[i + 1] = 0; d.data[i + 2] = 255; d.data[i + 3] = wall ? 110 : 0;
    }
    g.putImageData(d, 0, 0);
    if (this.ghostKey === key) this.ghost = c;
  }

  // A new slide (the stored count changed): the focus maximum starts again.
  newSlide(n) {
    if (n !== this.slide) { this.slide = n; this.stats.focus_max = 0; }
  }

  running() { return this.abort !== null; }

  start() {
    if (this.abort) return;
    this.abort = new AbortController();
    this.read(this.abort.signal).catch(() => {}).finally(() => { this.abort = null; });
  }

  stop() { if (this.abort) this.abort.abort(); }

  async read(signal) {
    const res = await fetch('/v1/preview/stream.mjpg', { headers: { Authorization: `Bearer ${token()}` }, signal, cache: 'no-store' });
    if (!res.ok) { this.facts.textContent = (await res.json().catch(() => ({}))).error || `viewfinder: ${res.status}`; return; }
    const reader = res.body.getReader();
    let buf = new Uint8Array(0);
    const boundary = enc.encode(BOUNDARY);
    const blank = enc.encode('\r\n\r\n');
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      const joined = new Uint8Array(buf.length + value.length);
      joined.set(buf);
      joined.set(value, buf.length);
      buf = joined;
      for (;;) {
        const start = indexOf(buf, boundary);
        if (start < 0) break;
        const headEnd = indexOf(buf, blank, start);
        if (headEnd < 0) break;
        const head = dec.decode(buf.subarray(start, headEnd));
        const length = Number((/Content-Length: (\d+)/i.exec(head) || [])[1] || 0);
        const bodyStart = headEnd + 4;
        if (buf.length < bodyStart + length) break;
        const body = buf.slice(bodyStart, bodyStart + length);
        buf = buf.slice(bodyStart + length);
        const field = (name) => Number((new RegExp(`${name}: (\\d+)`, 'i').exec(head) || [])[1] || 0);
        if (/image\/jpeg/i.test(head)) await this.show(body, field('X-Frame'), field('X-Frame-Time'));
      }
    }
  }

  // Frame-to-screen latency: from when the camera gave the frame (the
  // daemon's X-Frame-Time, wall clock) to the animation frame that paints
  // it; on one machine both clocks are the same. The last 512 are kept.
  recordLatency(captured) {
    if (!captured) return;
    requestAnimationFrame(() => {
      const l = this.stats.latencies;
      l.push(performance.timeOrigin + performance.now() - captured);
      if (l.length > 512) l.shift();
    });
  }

  async show(jpeg, seq, captured) {
    const bitmap = await createImageBitmap(new Blob([jpeg], { type: 'image/jpeg' }));
    const c = this.canvas;
    if (c.width !== bitmap.width) { c.width = bitmap.width; c.height = bitmap.height; }
    const g = c.getContext('2d', { willReadFrequently: true });
    g.drawImage(bitmap, 0, 0);
    bitmap.close();
    this.recordLatency(captured);
    const { data, width, height } = g.getImageData(0, 0, c.width, c.height);
    const grey = new Float32Array(width * height);
    const hist = [new Uint32Array(64), new Uint32Array(64), new Uint32Array(64)];
    let clipped = 0;
    for (let i = 0, p = 0; i < data.length; i += 4, ++p) {
      const r = data[i], gr = data[i + 1], b = data[i + 2];
      grey[p] = 0.299 * r + 0.587 * gr + 0.114 * b;
      hist[0][r >> 2]++; hist[1][gr >> 2]++; hist[2][b >> 2]++;
      if (r >= 254 || gr >= 254 || b >= 254) ++clipped;
    }
    const s = this.stats;
    // Drawn after the figures were taken from the frame alone.
    if (this.ghost && this.ghostOn && this.ghostOn()) g.drawImage(this.ghost, 0, 0);
    s.focus = focusMeasure(grey, width, height);
    s.focus_max = Math.max(s.focus_max, s.focus);
    s.clipped = clipped / (width * height);
    s.seq = seq;
    const now = performance.now();
    if (s.frames === 0) s.first_ms = now;
    s.last_ms = now;
    ++s.frames;
    this.drawHistogram(hist);
    this.facts.textContent = `focus ${s.focus.toFixed(0)} (best for this slide ${s.focus_max.toFixed(0)}) · ` +
      `clipped ${(100 * s.clipped).toFixed(2)} % · frame ${seq}`;
  }

  drawHistogram(hist) {
    const c = this.histogram;
    const g = c.getContext('2d');
    g.clearRect(0, 0, c.width, c.height);
    const top = Math.max(1, ...hist.flatMap((h) => [...h]));
    ['rgba(200,0,0,0.6)', 'rgba(0,150,0,0.6)', 'rgba(0,0,200,0.6)'].forEach((colour, ch) => {
      g.strokeStyle = colour;
      g.beginPath();
      hist[ch].forEach((v, i) => {
        const x = (i / 63) * c.width, y = c.height - (v / top) * c.height;
        if (i) g.lineTo(x, y); else g.moveTo(x, y);
      });
      g.stroke();
    });
  }
}
