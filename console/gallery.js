// SPDX-License-Identifier: AGPL-3.0-or-later
// The gallery of the session's sections: one card per section with its
// thumbnail and badges (the verdict in words), and the detail view.
import { fileUrl, fileJson } from './api.js';
import { drawInSection, registrationOverlay } from './registration.js';

// What a section record (GET /v1/sessions/<id>/sections) says, in words.
export function badges(s) {
  if (s.verdict === 'cut_not_imaged') return ['cut, not imaged'];
  const out = [];
  if (s.verdict === 'failed') out.push('failed');
  if (s.verdict === 'low_confidence') out.push('low confidence');
  const note = (s.note || '').toLowerCase();
  if (/repeat|unmoved|same slide|frozen/.test(note)) out.push('same slide again');
  for (const a of s.anomalies || []) {
    const word = a.kind === 'double_layer' ? 'fold' : a.serious ? 'bubble' : 'dust';
    if (!out.includes(word)) out.push(word);
  }
  if (/tear/.test(note) && !out.includes('tear')) out.push('tear');
  if (out.length === 0) out.push('ok');
  return out;
}

// Flagged: anything the operator should look at before the next cut.
export function flagged(s) {
  return s.verdict !== 'ok' || (s.anomalies || []).some((a) => a.serious);
}

export class Gallery {
  constructor(root, countEl, onFlag) {
    this.root = root;
    this.countEl = countEl;
    this.onFlag = onFlag;
    this.cards = new Map();  // index -> element
    this.session = null;
  }

  reset(session) {
    if (session === this.session) return;
    this.session = session;
    this.cards.clear();
    this.root.replaceChildren();
    this.countEl.textContent = '';
  }

  update(sections) {
    this.sections = sections;
    for (const s of sections) {
      const key = `${s.index}:${s.verdict}`;
      const old = this.cards.get(s.index);
      if (old && old.dataset.key === key) continue;
      const card = this.card(s, key);
      if (old) old.replaceWith(card); else this.insert(card, s.index);
      this.cards.set(s.index, card);
      if (!old && flagged(s)) this.onFlag(s);
    }
    const flaggedCount = sections.filter(flagged).length;
    this.countEl.textContent = `(${sections.length}, ${flaggedCount} flagged)`;
  }

  insert(card, index) {
    const after = [...this.cards.entries()].filter(([i]) => i > index).sort((a, b) => a[0] - b[0])[0];
    if (after) after[1].before(card); else this.root.append(card);
  }

  card(s, key) {
    const el = document.createElement('figure');
    el.className = 'card';
    el.dataset.key = key;
    el.dataset.index = s.index;
    if (flagged(s)) el.classList.add('flagged');
    if (s.verdict === 'cut_not_imaged') el.classList.add('missing');
    const img = document.createElement('img');
    img.alt = `section ${s.index}`;
    if (!s.thumbnail) img.hidden = true;
    if (s.thumbnail) fileUrl(this.session, s.thumbnail).then((u) => { img.src = u; }).catch(() => { img.alt += ' (no thumbnail)'; });
    const cap = document.createElement('figcaption');
    const title = document.createElement('b');
    title.textContent = String(s.index).padStart(4, '0') + ' ';
    cap.append(title);
    for (const b of badges(s)) {
      const span = document.createElement('span');
      span.className = 'badge';
      span.textContent = b;
      cap.append(span);
    }
    const facts = document.createElement('div');
    facts.className = 'facts';
    facts.textContent = s.verdict === 'cut_not_imaged' ? s.note
      : `confidence ${s.confidence.toFixed(2)} · porosity ${(100 * s.porosity).toFixed(1)} %`;
    cap.append(facts);
    el.append(img, cap);
    if (s.verdict !== 'cut_not_imaged') el.addEventListener('click', () => this.open(s));
    return el;
  }

  // The previous imaged section over this one, before and after registration.
  async showRegistration(s) {
    const prev = (this.sections || []).filter((p) => p.index < s.index && p.verdict !== 'cut_not_imaged').pop();
    const $ = (id) => document.getElementById(id);
    this.registration = null;
    try {
      this.registration = await registrationOverlay(this.session, s, prev, $('reg-before'), $('reg-after'), $('reg-facts'));
    } catch (e) {
      $('reg-facts').textContent = `registration overlay: ${e.message}`;
    }
  }

  // The section at full resolution, its wall mask over it, its sidecar.
  async open(s) {
    const dialog = document.getElementById('detail');
    const canvas = document.getElementById('detail-canvas');
    const maskBox = document.getElementById('detail-mask');
    document.getElementById('detail-title').textContent = `Section ${s.index}: ${badges(s).join(', ')}${s.note ? ' — ' + s.note : ''}`;
    document.getElementById('detail-sidecar').textContent = '…';
    dialog.showModal();
    const [imgUrl, maskUrl] = await Promise.all([fileUrl(this.session, s.image), fileUrl(this.session, s.mask).catch(() => null)]);
    const load = (u) => new Promise((ok, bad) => { const i = new Image(); i.onload = () => ok(i); i.onerror = bad; i.src = u; });
    const image = await load(imgUrl);
    const mask = maskUrl ? await load(maskUrl) : null;
    const draw = () => {
      canvas.width = image.width;
      canvas.height = image.height;
      const g = canvas.getContext('2d');
      g.drawImage(image, 0, 0);
      if (mask && maskBox.checked) {
        g.globalAlpha = 0.35;
        g.globalCompositeOperation = 'multiply';
        // The mask is in the reference frame: brought into this section's pixels.
        if (s.to_reference) drawInSection(g, mask, s.to_reference);
        else g.drawImage(mask, 0, 0, image.width, image.height);
        g.globalAlpha = 1;
        g.globalCompositeOperation = 'source-over';
      }
    };
    maskBox.onchange = draw;
    draw();
    this.showRegistration(s);
    fileJson(this.session, s.sidecar)
      .then((j) => { document.getElementById('detail-sidecar').textContent = JSON.stringify({ ...j, pipeline: s }, null, 2); })
      .catch((e) => { document.getElementById('detail-sidecar').textContent = e.message; });
  }
}
