// The page's clip edits (static/js/model.js): pure functions of the clip's data.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { STATIC_JS, seeded } from './seeded.mjs';

const M = await import(new URL('model.js', STATIC_JS));

const clip = () => M.normalizeClip({
  arm: 'desk6', fps: 100,
  tracks: { base_yaw: { keys: [[0, 0], [1, 20], [2, 0]], spans: [{ from: 0, to: 1, ease: 'smoothstep' }] },
    elbow_pitch: { keys: [{ t: 0, deg: 10 }, { t: 1.5, deg: 30 }] } },
  weights: { wave: { keys: [[0, 0], [2, 1]] } },
});

test('compact keys become tables; rows come in the arm order, then the weights', () => {
  const c = clip();
  assert.deepEqual(c.tracks.base_yaw.keys[1], { t: 1, deg: 20 });
  assert.deepEqual(c.weights.wave.keys[1], { t: 2, w: 1 });
  const rows = M.rowsOf(c, { joint_names: ['base_yaw', 'shoulder', 'elbow_pitch'] });
  assert.deepEqual(rows.map((r) => r.id), ['track:base_yaw', 'track:elbow_pitch', 'weight:wave']);
  assert.equal(M.clipDuration(c), 2);
});

test('key ids round-trip and group by row, sorted', () => {
  const sel = new Set([M.keyId('track:base_yaw', 2), M.keyId('track:base_yaw', 0), M.keyId('weight:wave', 1)]);
  assert.deepEqual(M.parseKeyId('track:a#b#3'), { rowId: 'track:a#b', index: 3 });
  assert.deepEqual([...M.byRow(sel)], [['track:base_yaw', [0, 2]], ['weight:wave', [1]]]);
});

test('shifting a key moves the span end on it and keeps the keys sorted', () => {
  const c = clip();
  const sel = M.shiftKeys(c, new Set(['track:base_yaw#1']), 1.5, 5);
  assert.deepEqual(c.tracks.base_yaw.keys.map((k) => k.t), [0, 2, 2.5]);
  assert.deepEqual([...sel], ['track:base_yaw#2']);
  assert.equal(c.tracks.base_yaw.keys[2].deg, 25);
  assert.equal(c.tracks.base_yaw.spans[0].to, 2.5);
});

test('deleting every key of a track removes the track; its spans go with their keys', () => {
  const c = clip();
  M.deleteKeys(c, new Set(['track:elbow_pitch#0', 'track:elbow_pitch#1', 'track:base_yaw#1']));
  assert.equal(c.tracks.elbow_pitch, undefined);
  assert.equal(c.tracks.base_yaw.spans, undefined);
});

test('copy and paste keep the keys relative times; setKeyFields removes with null', () => {
  const c = clip();
  const items = M.copyKeys(c, new Set(['track:base_yaw#1', 'track:base_yaw#2']));
  assert.deepEqual(items.map((it) => it.key.t), [0, 1]);
  const sel = M.pasteKeys(c, items, 3);
  assert.deepEqual(c.tracks.base_yaw.keys.map((k) => k.t), [0, 1, 2, 3, 4]);
  assert.equal(sel.size, 2);
  M.setKeyFields(c, sel, { ease: 'sine_in', mode: 'arc' });
  assert.equal(c.tracks.base_yaw.keys[3].ease, 'sine_in');
  assert.equal(c.tracks.base_yaw.keys[3].mode, undefined, 'arc is for the effector only');
  M.setKeyFields(c, sel, { ease: null });
  assert.equal(c.tracks.base_yaw.keys[3].ease, undefined);
});

test('sampleRows interpolates linearly between samples and holds the ends (seeded)', () => {
  const rand = seeded(7);
  const ts = [0, 0.5, 1.25, 2];
  const rows = ts.map((t) => [3 * t, -t + 1]);
  for (let i = 0; i < 200; i++) {
    const t = -0.5 + 3 * rand();
    const tc = Math.min(2, Math.max(0, t));
    const [a, b] = M.sampleRows(ts, rows, t);
    assert.ok(Math.abs(a - 3 * tc) < 1e-9 && Math.abs(b - (1 - tc)) < 1e-9, `t=${t}`);
  }
  assert.deepEqual(M.sampleRows([], [], 1), []);
});

test('insertKeys keys the planned pose at the playhead, replacing a key within half a frame', () => {
  const c = clip();
  const state = { arm: { joint_names: ['base_yaw', 'elbow_pitch'] },
    plan: { t_s: [0, 1, 2], q_deg: [[0, 10], [20, 20], [0, 30]], ee_path_m: [[0, 0, 0], [0, 0, 0], [0, 0, 0]] } };
  const sel = M.insertKeys(c, state, ['track:elbow_pitch', 'weight:wave'], 0.5);
  assert.deepEqual(c.tracks.elbow_pitch.keys[1], { t: 0.5, deg: 15 });
  assert.deepEqual(c.weights.wave.keys[1], { t: 0.5, w: 0.25 });
  assert.deepEqual([...sel], ['track:elbow_pitch#1', 'weight:wave#1']);
  M.insertKeys(c, state, ['track:elbow_pitch'], 0.503);
  assert.equal(c.tracks.elbow_pitch.keys.length, 3, 'within half a frame: replaced');
});
