// The page's store (static/js/store.js): actions change the state, subscribers hear of the
// fields they asked for, nothing else writes the state.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { STATIC_JS } from './seeded.mjs';

const { Store } = await import(new URL('store.js', STATIC_JS));

const counter = () => new Store({ n: 0, label: 'a' }, {
  add: (st, k) => ({ n: st.n + k }),
  rename: (st, label) => ({ label }),
  nothing: () => null,
  bad: () => ({ other: 1 }),
});

test('an action makes a new frozen state from the fields it returns', () => {
  const s = counter();
  const before = s.state;
  assert.deepEqual(s.act.add(2), ['n']);
  assert.deepEqual(s.state, { n: 2, label: 'a' });
  assert.equal(before.n, 0, 'the old state is left as it was');
  assert.ok(Object.isFrozen(s.state));
  assert.throws(() => { 'use strict'; s.state.n = 5; }, TypeError);
  assert.ok(Object.isFrozen(s.act));
});

test('subscribers hear of the fields they asked for, once per action, after it', () => {
  const s = counter();
  const heard = [];
  s.subscribe(['n'], (st, changed) => heard.push(['n', st.n, changed]));
  s.subscribe(null, (st, changed) => heard.push(['any', changed]));
  s.act.add(1);
  s.act.rename('b');
  s.act.rename('b'); // no change: nobody hears
  s.act.nothing();
  assert.deepEqual(heard, [['n', 1, ['n']], ['any', ['n']], ['any', ['label']]]);
});

test('a subscription ends; an unknown field is refused by name', () => {
  const s = counter();
  let calls = 0;
  const end = s.subscribe(['label'], () => { calls += 1; });
  s.act.rename('x');
  end();
  s.act.rename('y');
  assert.equal(calls, 1);
  assert.throws(() => s.act.bad(), /action bad sets unknown field other/);
  assert.equal(s.state.n, 0);
  assert.throws(() => s.subscribe(['nope'], () => {}), /no field nope/);
});
