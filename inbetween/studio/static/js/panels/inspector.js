// The key inspector: the selected key's time, value, mode, ease and slopes, the effector
// key's tool position and orientation, a span's ease over several keys; with no key
// selected, the picked rows' track settings and a new track for an unkeyed joint.

import { $, el, select } from '../dom.js';
import { byRow, modeOf, parseKeyId, tableOf } from '../model.js';
import { EASINGS, EFFECTOR_MODES, MODES, SLOPE_MODES } from '../vocab.js';

export class KeyInspector {
  constructor(app) {
    this.app = app;
  }

  update() {
    const app = this.app;
    const body = $('key-body');
    body.replaceChildren();
    if (!app.clip) return;
    const sel = [...app.selection].map(parseKeyId);
    if (!sel.length) {
      const rows = [...app.pickedRows];
      body.append(el('p', { class: 'hint' }, rows.length
        ? `Insert (I) keys ${rows.join(', ')} at the playhead.`
        : 'Click a key to edit it; drag to move; right click for mode and ease. I inserts keys on every track at the playhead.'));
      const unkeyed = app.state.arm.joint_names.filter((n) => !(n in (app.clip.tracks || {})));
      const driven = new Set(this.drivenJoints());
      const free = unkeyed.filter((n) => !driven.has(n));
      if (free.length) {
        const s = select([['', 'add a track for…'], ...free.map((n) => [n, n])], '', (v) => { if (v) app.insertKey([v]); }, 'key a joint that has no track');
        body.append(el('div', { class: 'row' }, s));
      }
      for (const rowId of rows) this.trackFields(body, rowId);
      return;
    }
    if (sel.length === 1) {
      const { rowId, index } = sel[0];
      const table = tableOf(app.clip, rowId);
      const k = table.keys[index];
      body.append(el('div', { class: 'hint' }, `${rowId.replace(':', ' ')} · key ${index}`));
      body.append(this.numField('time (s)', k.t, (v) => app.edit((c) => { tableOf(c, rowId).keys[index].t = v; }, 'key time'), 'k-t'));
      if ('deg' in k) body.append(this.numField('angle (°)', k.deg, (v) => app.edit((c) => { tableOf(c, rowId).keys[index].deg = v; }, 'key angle'), 'k-deg'));
      if ('w' in k) body.append(this.numField('weight', k.w, (v) => app.edit((c) => { tableOf(c, rowId).keys[index].w = v; }, 'key weight'), 'k-w'));
      if ('xyz_m' in k) {
        ['x', 'y', 'z'].forEach((a, i) => body.append(this.numField(`${a} (m)`, k.xyz_m[i], (v) => app.edit((c) => { tableOf(c, rowId).keys[index].xyz_m[i] = v; }, 'tool position'), `k-${a}`)));
        ['roll', 'pitch', 'yaw'].forEach((a, i) => body.append(this.numField(`${a} (°)`, k.rpy_deg ? k.rpy_deg[i] : null, (v) => app.edit((c) => {
          const key = tableOf(c, rowId).keys[index];
          key.rpy_deg = key.rpy_deg || [0, 0, 0];
          key.rpy_deg[i] = v;
        }, 'tool orientation'), `k-${a}`)));
      }
    } else {
      body.append(el('div', { class: 'hint' }, `${sel.length} keys selected on ${byRow(app.selection).size} row(s)`));
    }
    const keys = sel.map(({ rowId, index }) => tableOf(app.clip, rowId).keys[index]);
    const same = (f) => (keys.every((k) => (k[f] ?? '') === (keys[0][f] ?? '')) ? (keys[0][f] ?? '') : '*');
    const effector = sel.every((s) => s.rowId === 'effector');
    const modes = effector ? EFFECTOR_MODES : MODES;
    const mode = same('mode');
    body.append(el('label', { class: 'field' }, 'mode', select(
      [...(mode === '*' ? [['*', '(mixed)']] : []), ['', '(the track’s)'], ...modes.map((m) => [m, m])], mode,
      (v) => { if (v !== '*') app.setKeys({ mode: v || null }, 'key mode'); }, 'the interpolation of the segment leaving the key')));
    const ease = same('ease');
    body.append(el('label', { class: 'field' }, 'ease', select(
      [...(ease === '*' ? [['*', '(mixed)']] : []), ['', 'none'], ...EASINGS.map((m) => [m, m])], ease,
      (v) => { if (v !== '*') app.setKeys({ ease: v || null }, 'key ease'); }, 'the easing of the segment leaving the key')));
    // slopes: Bezier handles and Hermite tangents
    if (sel.length === 1 && 'deg' in keys[0]) {
      const { rowId, index } = sel[0];
      const table = tableOf(app.clip, rowId);
      const outMode = modeOf(app.clip, table, index);
      const inMode = index > 0 ? modeOf(app.clip, table, index - 1) : null;
      if (SLOPE_MODES.includes(outMode) || SLOPE_MODES.includes(inMode)) {
        for (const f of ['in_deg_s', 'out_deg_s']) {
          body.append(this.numField(f.replace('_deg_s', ' (°/s)'), keys[0][f] ?? null, (v) => app.setKeys({ [f]: v }, 'key slope'), `k-${f}`, 'auto'));
        }
      }
    }
    if (sel.length > 1) {
      body.append(el('label', { class: 'field' }, 'span ease', select(
        [['', 'ease over the selection…'], ['-', '(remove the span)'], ...EASINGS.map((m) => [m, m])], '',
        (v) => { if (v) app.easeSpan(v === '-' ? null : v); }, 'one easing from the first to the last selected key of each row')));
    }
  }

  // Joints the effector or a weighted pose moves (they cannot have their own track).
  drivenJoints() {
    const app = this.app;
    const out = [];
    if (app.clip.effector) out.push(...app.state.arm.chain_joints);
    for (const p of Object.keys(app.clip.weights || {})) out.push(...Object.keys((app.clip.poses || {})[p] || {}));
    return out;
  }

  trackFields(body, rowId) {
    const app = this.app;
    const t = tableOf(app.clip, rowId);
    if (!t) return;
    const modes = rowId === 'effector' ? EFFECTOR_MODES : MODES;
    body.append(el('div', { class: 'hint' }, `${rowId.replace(':', ' ')}: the track`));
    body.append(el('label', { class: 'field' }, 'mode', select(
      [['', '(the clip’s)'], ...modes.map((m) => [m, m])], t.mode || '', (v) => app.setTrack(rowId, { mode: v || null }), 'the interpolation of keys that name none')));
    if (rowId !== 'effector') {
      const cb = el('input', { type: 'checkbox', checked: t.monotone !== false, onchange: () => app.setTrack(rowId, { monotone: cb.checked ? null : false }) });
      body.append(el('label', { class: 'field' }, 'monotone', cb));
    } else {
      body.append(el('label', { class: 'field' }, 'solve', select([['keys', 'keys'], ['path', 'path']], t.solve || 'keys', (v) => app.setTrack(rowId, { solve: v }))));
    }
  }

  numField(label, value, onchange, id, placeholder = '') {
    const inp = el('input', { type: 'number', step: 'any', value: value == null ? '' : String(value), placeholder, id });
    inp.addEventListener('change', () => {
      const v = inp.value.trim() === '' ? null : +inp.value;
      if (v !== null && !Number.isFinite(v)) return;
      onchange(v);
    });
    inp.addEventListener('keydown', (e) => { if (e.key === 'Enter') inp.blur(); });
    return el('label', { class: 'field' }, label, inp);
  }
}
