// A seeded random number generator for the page's property tests (mulberry32): the same
// seed, the same cases, on every machine.

export function seeded(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

export const STATIC_JS = new URL('../../../../inbetween/studio/static/js/', import.meta.url);
