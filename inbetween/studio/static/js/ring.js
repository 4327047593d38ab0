// A ring of the last `capacity` entries: what the page's metrics keep (live mode adds ~50 a
// second), so that they never grow without bound.

export class Ring {
  constructor(capacity) {
    if (!(Number.isInteger(capacity) && capacity > 0)) throw new Error(`ring: capacity must be a whole number > 0, got ${capacity}`);
    this.capacity = capacity;
    this.items = [];
    this.start = 0; // the index of the oldest entry once the ring is full
    this.total = 0; // entries ever pushed
  }

  push(item) {
    if (this.items.length < this.capacity) this.items.push(item);
    else {
      this.items[this.start] = item;
      this.start = (this.start + 1) % this.capacity;
    }
    this.total += 1;
  }

  get length() { return this.items.length; }

  // The kept entries, oldest first (a new array).
  toArray() { return [...this.items.slice(this.start), ...this.items.slice(0, this.start)]; }
}
