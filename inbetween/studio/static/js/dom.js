// The DOM helpers the panels share: an element by id, an element built with its attributes,
// listeners and children, a <select> of options, a number for display.

export const $ = (id) => document.getElementById(id);

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) e.append(c.nodeType ? c : String(c));
  return e;
}

// options: [[value, label], ...]; onchange(value) when the user picks one.
export function select(options, value, onchange, title) {
  const s = el('select', { title, onchange: () => onchange(s.value) });
  for (const [v, label] of options) s.append(el('option', { value: v, selected: v === value }, label));
  return s;
}

export const fmtNum = (v, d = 3) => (v == null ? '—' : (+v).toFixed(d));
