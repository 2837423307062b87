// SPDX-License-Identifier: AGPL-3.0-or-later
// The sessions on disk (GET /v1/sessions): each with its figures (sections,
// missing, open or finished, species, specimen) and its files, which are
// fetched with the bearer header and handed to the browser as a download.
import { getJson, fileUrl } from './api.js';

function sizeInWords(bytes) {
  if (bytes >= 1e9) return `${(bytes / 1e9).toFixed(1)} GB`;
  if (bytes >= 1e6) return `${(bytes / 1e6).toFixed(1)} MB`;
  if (bytes >= 1e3) return `${(bytes / 1e3).toFixed(0)} kB`;
  return `${bytes} B`;
}

export class Sessions {
  constructor(table, error) {
    this.table = table;
    this.error = error;
    this.key = null;
    this.count = 0;
  }

  // Read again when the state or the session changes (a start, a finish).
  async refresh(st) {
    const key = `${st.state}/${st.session}/${st.open_session}`;
    if (key === this.key) return;
    this.key = key;
    try {
      this.show((await getJson('/v1/sessions')).sessions);
    } catch (e) {
      this.key = null;
      this.error.textContent = e.message;
    }
  }

  show(list) {
    const body = this.table.tBodies[0];
    body.replaceChildren();
    for (const s of [...list].reverse()) {
      const row = body.insertRow();
      row.dataset.id = s.id;
      const cell = (text) => { const c = row.insertCell(); c.textContent = text; return c; };
      cell(s.id);
      cell(s.finished ? 'finished' : 'open');
      cell([s.species, s.specimen].filter(Boolean).join(' · '));
      cell(`${s.sections}`);
      cell(`${s.missing}`);
      const files = cell('');
      for (const f of s.files || []) {
        const b = document.createElement('button');
        b.type = 'button';
        b.className = 'file';
        b.textContent = `${f.path} (${sizeInWords(f.bytes)})`;
        b.addEventListener('click', () => this.download(s.id, f.path));
        files.append(b);
      }
    }
    this.count = list.length;
  }

  async download(id, rel) {
    try {
      const a = document.createElement('a');
      a.href = await fileUrl(id, rel);
      a.download = `${id}-${rel.replaceAll('/', '-')}`;
      a.click();
      setTimeout(() => URL.revokeObjectURL(a.href), 60000);
    } catch (e) {
      this.error.textContent = e.message;
    }
  }
}
