// Tone mapping off the main thread: the check that the browser's float32 tone
// map reproduces the server's PNG (at 0 EV), and the exposure steps when the
// page has no WebGL2 (or the image is larger than a texture).
import { toneMap, countDiffering } from './tonemap.js';

let current = null;  // {id, hdr: Float32Array, integrator}

self.onmessage = (e) => {
  const msg = e.data;
  if (msg.type === 'load') {
    // Try the curve the job's integrator names first; if it does not
    // reproduce the PNG, the other one (whitted: ACES + gamma; flat: clamp).
    const hdr = new Float32Array(msg.hdr);
    const png = new Uint8ClampedArray(msg.png);
    const first = msg.curve === 'flat' ? 'flat' : 'whitted';
    const other = first === 'flat' ? 'whitted' : 'flat';
    let integrator = first;
    let mismatches = countDiffering(toneMap(hdr, new Uint8ClampedArray(png.length), 0, first), png);
    if (mismatches > 0) {
      const m = countDiffering(toneMap(hdr, new Uint8ClampedArray(png.length), 0, other), png);
      if (m < mismatches) {
        integrator = other;
        mismatches = m;
      }
    }
    current = { id: msg.id, hdr, integrator };
    self.postMessage({ type: 'loaded', id: msg.id, integrator, mismatches });
  } else if (msg.type === 'expose') {
    if (!current || current.id !== msg.id) return;
    const rgba = toneMap(current.hdr, new Uint8ClampedArray(current.hdr.length / 3 * 4), msg.exposure, current.integrator);
    self.postMessage({ type: 'exposed', id: msg.id, exposure: msg.exposure, rgba: rgba.buffer }, [rgba.buffer]);
  } else if (msg.type === 'clear') {
    current = null;
  }
};
