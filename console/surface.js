// SPDX-License-Identifier: AGPL-3.0-or-later
// The wall surface of a small scalar volume (wall share 0..1 per voxel, x
// fastest, then y, then z) by surface nets, the dual of marching cubes: one
// vertex in each cell the 0.5 level crosses (the mean of its edges'
// crossings), one quad across each crossed grid edge. It needs no case
// tables, gives a closed surface (the volume is padded with void) and about
// half the triangles marching cubes would. Returns positions (voxel units,
// the volume's origin at 0) and triangle indices.

// The cube's 12 edges as pairs of corner numbers (corner = x + 2y + 4z).
const EDGES = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];

export function surfaceNets(values, nx, ny, nz, iso = 0.5) {
  // Padded by one void voxel on every side, so the surface closes.
  const px = nx + 2, py = ny + 2, pz = nz + 2;
  const at = (x, y, z) => (x < 1 || y < 1 || z < 1 || x > nx || y > ny || z > nz ? 0
    : values[(x - 1) + nx * ((y - 1) + ny * (z - 1))]);
  const cell = new Int32Array((px - 1) * (py - 1) * (pz - 1)).fill(-1);
  const cid = (x, y, z) => x + (px - 1) * (y + (py - 1) * z);
  const positions = [];
  const v = new Float32Array(8);
  for (let z = 0; z < pz - 1; ++z)
    for (let y = 0; y < py - 1; ++y)
      for (let x = 0; x < px - 1; ++x) {
        let inside = 0;
        for (let c = 0; c < 8; ++c) {
          v[c] = at(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
          if (v[c] > iso) inside |= 1 << c;
        }
        if (inside === 0 || inside === 255) continue;
        let sx = 0, sy = 0, sz = 0, n = 0;
        for (const [a, b] of EDGES) {
          if (((inside >> a) & 1) === ((inside >> b) & 1)) continue;
          const t = (iso - v[a]) / (v[b] - v[a]);
          sx += (a & 1) + t * ((b & 1) - (a & 1));
          sy += ((a >> 1) & 1) + t * (((b >> 1) & 1) - ((a >> 1) & 1));
          sz += (a >> 2) + t * ((b >> 2) - (a >> 2));
          ++n;
        }
        cell[cid(x, y, z)] = positions.length / 3;
        // Padded coordinates back to the volume's: voxel centres at 0..n-1.
        positions.push(x + sx / n - 1, y + sy / n - 1, z + sz / n - 1);
      }
  const indices = [];
  const quad = (a, b, c, d, flip) => {
    if (a < 0 || b < 0 || c < 0 || d < 0) return;
    if (flip) indices.push(a, c, b, a, d, c); else indices.push(a, b, c, a, c, d);
  };
  // A grid edge from voxel (x,y,z) along one axis that the level crosses:
  // the four cells around it make one quad, facing out of the wall.
  for (let z = 1; z < pz - 1; ++z)
    for (let y = 1; y < py - 1; ++y)
      for (let x = 1; x < px - 1; ++x) {
        const here = at(x, y, z) > iso;
        if (here !== at(x + 1, y, z) > iso)
          quad(cell[cid(x, y - 1, z - 1)], cell[cid(x, y, z - 1)], cell[cid(x, y, z)], cell[cid(x, y - 1, z)], !here);
        if (here !== at(x, y + 1, z) > iso)
          quad(cell[cid(x - 1, y, z - 1)], cell[cid(x - 1, y, z)], cell[cid(x, y, z)], cell[cid(x, y, z - 1)], !here);
        if (here !== at(x, y, z + 1) > iso)
          quad(cell[cid(x - 1, y - 1, z)], cell[cid(x, y - 1, z)], cell[cid(x, y, z)], cell[cid(x - 1, y, z)], !here);
      }
  return { positions: new Float32Array(positions), indices: new Uint32Array(indices) };
}
