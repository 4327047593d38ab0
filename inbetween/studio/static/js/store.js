// A small store: the page's view state in one frozen object, changed only by named actions,
// each a pure function (state, ...args) -> the fields it changes. Views subscribe to the
// fields they draw and are told after each action that changed one of them; no view writes
// another's state, they all ask the store (store.act.name(...)).

export class Store {
  // initial: the state's fields and their first values (an action may change only these);
  // actions: name -> (state, ...args) => ({ field: value, ... }) or null (no change).
  constructor(initial, actions) {
    this.state = Object.freeze({ ...initial });
    this.subscribers = [];
    this.act = {};
    for (const [name, action] of Object.entries(actions)) {
      this.act[name] = (...args) => this.dispatch(name, action, args);
    }
    Object.freeze(this.act);
  }

  // Run an action; returns the names of the fields it changed (by identity: a field holding
  // a Set or an object changes when the action gives a new one).
  dispatch(name, action, args) {
    const patch = action(this.state, ...args) || {};
    const changed = [];
    for (const [field, value] of Object.entries(patch)) {
      if (!(field in this.state)) throw new Error(`store: action ${name} sets unknown field ${field}`);
      if (!Object.is(value, this.state[field])) changed.push(field);
    }
    if (!changed.length) return changed;
    this.state = Object.freeze({ ...this.state, ...patch });
    for (const s of [...this.subscribers]) {
      if (!s.fields || s.fields.some((f) => changed.includes(f))) s.fn(this.state, changed);
    }
    return changed;
  }

  // Call fn(state, changedFields) after every action that changes one of `fields` (null:
  // any); returns the function that ends the subscription.
  subscribe(fields, fn) {
    for (const f of fields || []) if (!(f in this.state)) throw new Error(`store: no field ${f} to subscribe to`);
    const s = { fields, fn };
    this.subscribers.push(s);
    return () => { this.subscribers = this.subscribers.filter((x) => x !== s); };
  }
}
