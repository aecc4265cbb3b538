// Tone mapping of the linear float result, done in the browser so that the
// exposure slider needs no round trip. It follows core/image/image.cpp step by step
// in float32 arithmetic (Math.fround), so that at exposure 0 the result equals
// the server's PNG byte for byte:
//   whitted: v * 2^exposure -> ACES fit x(2.51x+0.03)/(x(2.43x+0.59)+0.14)
//            clamped to [0,1] -> pow(1/2.2) -> round(255 v)
//   flat:    v * 2^exposure clamped to [0,1] -> round(255 v)

const f = Math.fround;
const A = f(2.51), B = f(0.03), C = f(2.43), D = f(0.59), E = f(0.14);
const INV_GAMMA = f(1 / f(2.2));
const F255 = f(255);

/** ACES rational fit in float32, clamped to [0, 1]. */
export function aces(x) {
  const num = f(x * f(f(A * x) + B));
  const den = f(f(x * f(f(C * x) + D)) + E);
  const v = f(num / den);
  return v < 0 ? 0 : v > 1 ? 1 : v;  // NaN stays NaN here, as std::clamp does
}

/** One channel of linear radiance to 8 bits, as the server's encode_channel. */
export function encodeChannel(v, integrator = 'whitted') {
  if (integrator === 'whitted') v = f(Math.pow(aces(v), INV_GAMMA));
  if (!(v > 0)) v = 0;  // also maps NaN to 0
  if (v > 1) v = 1;
  // std::lround rounds halves away from zero; v*255 >= 0 here.
  return Math.floor(f(v * F255) + 0.5);
}

/**
 * Tone-maps float RGB (3 floats a pixel, rows top to bottom) into RGBA bytes.
 * @param {Float32Array} hdr
 * @param {Uint8ClampedArray} out RGBA, 4 bytes a pixel
 * @param {number} exposure stops (0 = as the server renders)
 * @param {'whitted'|'flat'} integrator
 */
export function toneMap(hdr, out, exposure = 0, integrator = 'whitted') {
  const scale = f(Math.pow(2, exposure));
  const n = hdr.length / 3;
  for (let i = 0, j = 0, k = 0; i < n; ++i, j += 3, k += 4) {
    out[k] = encodeChannel(f(hdr[j] * scale), integrator);
    out[k + 1] = encodeChannel(f(hdr[j + 1] * scale), integrator);
    out[k + 2] = encodeChannel(f(hdr[j + 2] * scale), integrator);
    out[k + 3] = 255;
  }
  return out;
}

/** Number of pixels whose RGB differs between two RGBA byte arrays. */
export function countDiffering(a, b) {
  let n = 0;
  for (let k = 0; k < a.length; k += 4) {
    if (a[k] !== b[k] || a[k + 1] !== b[k + 1] || a[k + 2] !== b[k + 2]) ++n;
  }
  return n;
}
