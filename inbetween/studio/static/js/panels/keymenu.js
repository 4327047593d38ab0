// The key menu (right click on keys): mode, ease, copy, delete.

import { $, el } from '../dom.js';
import { parseKeyId, tableOf } from '../model.js';
import { EASINGS, EFFECTOR_MODES, MODES } from '../vocab.js';

export class KeyMenu {
  constructor(app) {
    this.app = app;
    document.addEventListener('mousedown', (e) => {
      if (!$('menu').hidden && !$('menu').contains(e.target)) this.close();
    });
  }

  open(x, y) {
    const app = this.app;
    const m = $('menu');
    m.replaceChildren();
    const sel = [...app.selection].map(parseKeyId);
    const keys = sel.map(({ rowId, index }) => tableOf(app.clip, rowId).keys[index]);
    const cur = (f) => (keys.length === 1 ? keys[0][f] ?? '' : null);
    const effector = sel.every((s) => s.rowId === 'effector');
    const item = (label, fn, current) => el('button', { class: current ? 'current' : '', onclick: () => { this.close(); fn(); } }, label);
    const left = el('div', { class: 'col' });
    const right = el('div', { class: 'col' });
    left.append(el('div', { class: 'group' }, 'mode'));
    left.append(item('(the track’s)', () => app.setKeys({ mode: null }, 'key mode'), cur('mode') === ''));
    for (const mode of effector ? EFFECTOR_MODES : MODES) left.append(item(mode, () => app.setKeys({ mode }, 'key mode'), cur('mode') === mode));
    left.append(el('div', { class: 'group' }, 'keys'));
    left.append(item('copy (Ctrl+C)', () => app.copy()));
    left.append(item('delete (Del)', () => app.deleteSelected()));
    right.append(el('div', { class: 'group' }, 'ease'));
    right.append(item('none', () => app.setKeys({ ease: null }, 'key ease'), cur('ease') === ''));
    for (const ease of EASINGS) right.append(item(ease, () => app.setKeys({ ease }, 'key ease'), cur('ease') === ease));
    m.append(left, right);
    m.hidden = false;
    const r = m.getBoundingClientRect();
    m.style.left = `${Math.min(x, innerWidth - r.width - 4)}px`;
    m.style.top = `${Math.max(4, Math.min(y, innerHeight - r.height - 4))}px`;
  }

  close() { $('menu').hidden = true; }
}
