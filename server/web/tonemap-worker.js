// Tone mapping off the main thread, so that dragging the exposure slider over
// a 1920x1080 float image keeps the page responsive.
import { toneMap, countDiffering } from './tonemap.js';

let current = null;  // {id, hdr: Float32Array, integrator}

self.onmessage = (e) => {
  const msg = e.data;
  if (msg.type === 'load') {
    // The integrator is not in the job status: find which mapping reproduces the
    // server's PNG (whitted: ACES + gamma; flat: the colour as it is).
    const hdr = new Float32Array(msg.hdr);
    const png = new Uint8ClampedArray(msg.png);
    let rgba = toneMap(hdr, new Uint8ClampedArray(png.length), 0, 'whitted');
    let integrator = 'whitted';
    let mismatches = countDiffering(rgba, png);
    if (mismatches > 0) {
      const flat = toneMap(hdr, new Uint8ClampedArray(png.length), 0, 'flat');
      const m = countDiffering(flat, png);
      if (m < mismatches) {
        rgba = flat;
        integrator = 'flat';
        mismatches = m;
      }
    }
    current = { id: msg.id, hdr, integrator };
    self.postMessage({ type: 'loaded', id: msg.id, integrator, mismatches, rgba: rgba.buffer }, [rgba.buffer]);
  } else if (msg.type === 'expose') {
    if (!current || current.id !== msg.id) return;
    const rgba = toneMap(current.hdr, new Uint8ClampedArray(current.hdr.length / 3 * 4), msg.exposure, current.integrator);
    self.postMessage({ type: 'exposed', id: msg.id, seq: msg.seq, exposure: msg.exposure, rgba: rgba.buffer }, [rgba.buffer]);
  } else if (msg.type === 'clear') {
    current = null;
  }
};
