// SPDX-License-Identifier: AGPL-3.0-or-later
// The section view's registration overlay: the previous imaged section's
// wall mask (magenta) over this section's thumbnail, before registration
// (each mask where its own section showed it, as both were imaged) and after
// it (where the registration puts the previous section's walls in this
// one). The masks are in the reference frame (pipeline/masks/); a section's
// `to_reference` (affine, its pixels -> reference pixels) brings one back
// into a section's own pixels. With how well the walls agree (intersection
// over union of the two wall masks) in each case.
import { fileUrl } from './api.js';

// [[a, b, tx], [c, d, ty]] maps section pixels to reference pixels.
function invert([[a, b, tx], [c, d, ty]]) {
  const det = a * d - b * c;
  const ia = d / det, ib = -b / det, ic = -c / det, id = a / det;
  return [[ia, ib, -(ia * tx + ib * ty)], [ic, id, -(ic * tx + id * ty)]];
}

// A 2D context that draws a reference-frame image into the pixels of the
// section `to_reference` belongs to, scaled by k.
export function drawInSection(g, image, toReference, k = 1) {
  const m = invert(toReference);
  g.setTransform(k * m[0][0], k * m[1][0], k * m[0][1], k * m[1][1], k * m[0][2], k * m[1][2]);
  g.drawImage(image, 0, 0);
  g.setTransform(1, 0, 0, 1, 0, 0);
}

const load = (url) => new Promise((ok, bad) => { const i = new Image(); i.onload = () => ok(i); i.onerror = bad; i.src = url; });

// The wall pixels (255) of a reference-frame mask in the pixels of the
// section `toReference` belongs to, at the canvas's size (scale k).
function wallOf(mask, w, h, k, toReference) {
  const c = new OffscreenCanvas(w, h);
  const g = c.getContext('2d', { willReadFrequently: true });
  drawInSection(g, mask, toReference, k);
  const d = g.getImageData(0, 0, w, h).data;
  const wall = new Uint8Array(w * h);
  for (let i = 0; i < wall.length; ++i) wall[i] = d[4 * i] > 127 ? 1 : 0;
  return wall;
}

function draw(canvas, thumb, prevWall) {
  const g = canvas.getContext('2d');
  g.drawImage(thumb, 0, 0, canvas.width, canvas.height);
  const over = g.getImageData(0, 0, canvas.width, canvas.height);
  for (let i = 0; i < prevWall.length; ++i)
    if (prevWall[i]) { over.data[4 * i] = 255; over.data[4 * i + 1] = 0; over.data[4 * i + 2] = 255; }
  const blended = g.getImageData(0, 0, canvas.width, canvas.height);
  for (let i = 0; i < over.data.length; i += 4)
    for (let ch = 0; ch < 3; ++ch) blended.data[i + ch] = (blended.data[i + ch] + over.data[i + ch]) >> 1;
  g.putImageData(blended, 0, 0);
}

function iou(a, b) {
  let both = 0, either = 0;
  for (let i = 0; i < a.length; ++i) { both += a[i] & b[i]; either += a[i] | b[i]; }
  return either ? both / either : 0;
}

// Draws both views; returns {previous, before, after} (the wall IoUs), or null without a previous section.
export async function registrationOverlay(session, s, prev, before, after, facts) {
  if (!prev || !s.to_reference || !prev.to_reference) {
    facts.textContent = 'No previous imaged section to compare with.';
    before.getContext('2d').clearRect(0, 0, before.width, before.height);
    after.getContext('2d').clearRect(0, 0, after.width, after.height);
    return null;
  }
  const [thumb, mask, prevMask] = await Promise.all([s.thumbnail, s.mask, prev.mask].map(async (rel) => {
    const url = await fileUrl(session, rel);
    try { return await load(url); } finally { URL.revokeObjectURL(url); }
  }));
  const w = before.width, h = Math.round(w * mask.height / mask.width), k = w / mask.width;
  for (const c of [before, after]) c.height = h;
  const own = wallOf(mask, w, h, k, s.to_reference);
  const raw = wallOf(prevMask, w, h, k, prev.to_reference);       // where the previous section showed it
  const registered = wallOf(prevMask, w, h, k, s.to_reference);   // where registration puts it in this one
  draw(before, thumb, raw);
  draw(after, thumb, registered);
  const r = { previous: prev.index, before: iou(own, raw), after: iou(own, registered) };
  facts.textContent = `Walls of section ${r.previous} and this one agree ${(100 * r.before).toFixed(0)} % before registration, ` +
    `${(100 * r.after).toFixed(0)} % after (intersection over union).`;
  return r;
}
