// SPDX-License-Identifier: AGPL-3.0-or-later
// Surface nets (surface.js) off the page's main thread, so that orbiting,
// the gallery and the polls go on while a long stack's surface is rebuilt.
// In: {id, values, nx, ny, nz}; out: {id, positions, indices, ms}.
import { surfaceNets } from './surface.js';

self.onmessage = (e) => {
  const { id, values, nx, ny, nz } = e.data;
  const t0 = performance.now();
  const { positions, indices } = surfaceNets(values, nx, ny, nz);
  self.postMessage({ id, positions, indices, ms: performance.now() - t0 }, [positions.buffer, indices.buffer]);
};
