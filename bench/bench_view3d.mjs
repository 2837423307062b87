// SPDX-License-Identifier: AGPL-3.0-or-later
// The console's 3D view (console/view3d.js) in Debian's chromium, headless,
// software rendering (SwiftShader through ANGLE, as in the browser test):
// the wall surface of N synthetic sections (80 x 64 binned slices of a
// honeycomb of cells that drift along the stack, a flagged section every
// tenth), the time surface nets take to rebuild it, and the frame rate
// orbiting (each frame rendered and finished). A reference is measured in
// the same run: the empty scene's frame rate (the clear alone).
// Usage: node bench/bench_view3d.mjs [N ...]   (default 5 50 200)
import http from 'node:http';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const consoleDir = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', 'console');
const require = createRequire(path.join(consoleDir, 'package.json'));
const puppeteer = require('puppeteer-core');
const counts = process.argv.slice(2).map(Number);
if (counts.length === 0) counts.push(5, 50, 200);

const page = `<!doctype html>
<script type="module">
import { View3d, BIN_W } from './view3d.js';
const H = 64;
function slice(z) {
  const out = new Float32Array(BIN_W * H);
  for (let y = 0; y < H; ++y)
    for (let x = 0; x < BIN_W; ++x) {
      // Cells about 9 binned px across, walls about 2, drifting with z.
      const u = (x + 0.05 * z) / 9, v = (y + 0.03 * z + (Math.floor(u) % 2) * 4.5) / 9;
      const d = Math.min(u - Math.floor(u), Math.ceil(u) - u, v - Math.floor(v), Math.ceil(v) - v);
      out[y * BIN_W + x] = d < 0.12 ? 1 : 0;
    }
  return out;
}
window.run = async (n, frames) => {
  const canvas = document.createElement('canvas');
  canvas.width = 640;
  canvas.height = 400;
  document.body.replaceChildren(canvas);
  const view = new View3d(canvas);
  view.binH = H;
  view.maskSize = [1280, 1024];
  view.sections = [...Array(n).keys()].map((i) => ({ index: i, verdict: i % 10 === 9 ? 'low_confidence' : 'ok', mask: 'x' }));
  for (let i = 0; i < n; ++i) view.slices.set(i, slice(i));
  const empty = view.benchmark(frames);
  await view.rebuild();
  view.distance = 220 + 2 * n;
  const fps = view.benchmark(frames);
  return { empty, fps, ...view.stats() };
};
window.ready = true;
</script>`;

const server = http.createServer((req, res) => {
  const url = new URL(req.url, 'http://x');
  if (url.pathname === '/') { res.writeHead(200, { 'Content-Type': 'text/html' }); return res.end(page); }
  const file = url.pathname === '/vendor/three.module.js'
    ? path.join(consoleDir, 'node_modules', 'three', 'build', 'three.module.js') : path.join(consoleDir, path.basename(url.pathname));
  if (!fs.existsSync(file)) { res.writeHead(404); return res.end(); }
  res.writeHead(200, { 'Content-Type': 'text/javascript' });
  fs.createReadStream(file).pipe(res);
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  const tab = await browser.newPage();
  await tab.goto(`http://127.0.0.1:${server.address().port}/`);
  await tab.waitForFunction(() => window.ready);
  for (const n of counts) {
    const r = await tab.evaluate((k) => window.run(k, 60), n);
    console.log(`${n} sections: ${r.triangles} triangles, surface nets ${r.nets_ms.toFixed(0)} ms (rebuilt and drawn ${r.surface_ms.toFixed(0)} ms), reduction ${r.reduction}; orbiting ${r.fps.toFixed(1)} frames/s ` +
      `(empty scene ${r.empty.toFixed(1)} frames/s)`);
  }
} finally {
  await browser.close();
  server.close();
}
