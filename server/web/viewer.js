// The result view: the image at its real size or fitted to the window, the
// pixel under the cursor (8-bit as displayed and linear HDR from image.f32),
// and an exposure slider that re-tone-maps the float result in the browser
// (tonemap-worker.js); at 0 EV that equals the server's PNG.
import { getFloatImage, getPngPixels } from './api.js';

const fmt = (v) => (Number.isFinite(v) ? (Math.abs(v) >= 1000 ? v.toExponential(3) : v.toFixed(4)) : String(v));

export class Viewer {
  constructor(els) {
    this.els = els;
    this.ctx = els.canvas.getContext('2d', { willReadFrequently: true });
    this.seq = 0;          // bumps on every show()/clear(): late answers are dropped
    this.hdr = null;       // Float32Array, RGB
    this.pixels = null;    // ImageData on the canvas
    this.width = 0;
    this.height = 0;
    this.exposure = 0;
    this.busy = false;     // a tone-map request is in the worker
    this.pending = null;   // the latest exposure asked for meanwhile
    this.worker = new Worker(new URL('./tonemap-worker.js', import.meta.url), { type: 'module' });
    this.worker.onmessage = (e) => this.onWorker(e.data);
    this.worker.onerror = (e) => {
      e.preventDefault();
      this.els.check.textContent = 'tone mapping failed: ' + (e.message || 'worker error');
    };

    els.exposure.addEventListener('input', () => this.setExposure(Number(els.exposure.value)));
    els.exposureReset.addEventListener('click', () => {
      els.exposure.value = '0';
      this.setExposure(0);
    });
    els.fit.addEventListener('click', () => this.setFit(true));
    els.actual.addEventListener('click', () => this.setFit(false));
    els.canvas.addEventListener('mousemove', (e) => this.readout(e));
    els.canvas.addEventListener('mouseleave', () => {
      els.pixel.textContent = '';
    });
    new ResizeObserver(() => this.updateZoomLabel()).observe(els.viewer);
    this.clear('The rendered image appears here.');
  }

  setFit(fit) {
    this.els.viewer.classList.toggle('fit', fit);
    this.els.viewer.classList.toggle('actual', !fit);
    this.els.fit.classList.toggle('on', fit);
    this.els.actual.classList.toggle('on', !fit);
    this.els.fit.setAttribute('aria-pressed', String(fit));
    this.els.actual.setAttribute('aria-pressed', String(!fit));
    this.updateZoomLabel();
  }

  updateZoomLabel() {
    if (!this.width) return;
    const zoom = this.els.canvas.clientWidth / this.width;
    this.els.size.textContent = `${this.width}×${this.height} · ${Math.round(zoom * 100)}%`;
  }

  clear(message) {
    ++this.seq;
    this.hdr = null;
    this.pixels = null;
    this.width = this.height = 0;
    this.worker.postMessage({ type: 'clear' });
    const c = this.els.canvas;
    c.width = 0;
    c.height = 0;
    c.hidden = true;
    c.dataset.ready = 'false';
    delete c.dataset.job;
    this.els.empty.hidden = false;
    this.els.empty.textContent = message;
    this.els.size.textContent = '';
    this.els.pixel.textContent = '';
    this.els.check.textContent = '';
    this.els.exposure.disabled = true;
    this.els.exposureReset.disabled = true;
  }

  /** Shows a succeeded job's result. */
  async show(status) {
    const seq = ++this.seq;
    const c = this.els.canvas;
    c.dataset.ready = 'false';
    this.els.empty.hidden = false;
    this.els.empty.textContent = 'loading the result…';
    let png, hdr;
    try {
      [png, hdr] = await Promise.all([getPngPixels(status), getFloatImage(status)]);
    } catch (err) {
      if (seq === this.seq) this.clear(`could not load the result: ${err.message}`);
      return;
    }
    if (seq !== this.seq) return;
    this.width = png.width;
    this.height = png.height;
    this.hdr = hdr.data;
    c.width = png.width;
    c.height = png.height;
    c.hidden = false;
    c.dataset.job = status.id;
    this.els.empty.hidden = true;
    this.pixels = png;
    this.ctx.putImageData(png, 0, 0);  // the server's PNG at once; the browser tone map follows
    this.updateZoomLabel();
    this.els.check.textContent = 'tone mapping…';
    // copies go to the worker; this thread keeps the float data for the readout
    const hdrCopy = hdr.data.slice().buffer;
    const pngCopy = png.data.slice().buffer;
    this.busy = true;
    this.pending = null;
    this.worker.postMessage({ type: 'load', id: seq, hdr: hdrCopy, png: pngCopy }, [hdrCopy, pngCopy]);
  }

  setExposure(ev) {
    this.exposure = ev;
    this.els.exposureValue.textContent = (ev > 0 ? '+' : '') + ev.toFixed(1);
    if (!this.hdr) return;
    if (this.busy) {
      this.pending = ev;
      return;
    }
    this.busy = true;
    this.els.canvas.dataset.ready = 'false';
    this.worker.postMessage({ type: 'expose', id: this.seq, exposure: ev, seq: this.seq });
  }

  onWorker(msg) {
    if (msg.id !== this.seq) return;  // an answer about an image no longer shown
    this.busy = false;
    const c = this.els.canvas;
    if (msg.type === 'loaded') {
      const n = this.width * this.height;
      this.integrator = msg.integrator;
      this.els.check.textContent = msg.mismatches === 0
        ? `${msg.integrator} tone map in the browser = server PNG (${n} px)`
        : `browser tone map differs from the server PNG in ${msg.mismatches} of ${n} px`;
      c.dataset.integrator = msg.integrator;
      c.dataset.mismatches = String(msg.mismatches);
      // At 0 EV keep the server's own pixels (identical when mismatches is 0).
      if (msg.mismatches === 0) this.put(msg.rgba);
      this.els.exposure.disabled = false;
      this.els.exposureReset.disabled = false;
      if (this.exposure !== 0) {
        this.pending = null;
        this.setExposure(this.exposure);
        return;
      }
    } else if (msg.type === 'exposed') {
      this.put(msg.rgba);
      c.dataset.exposure = String(msg.exposure);
    }
    if (this.pending !== null) {
      const ev = this.pending;
      this.pending = null;
      this.setExposure(ev);
      return;
    }
    c.dataset.ready = 'true';
    c.dispatchEvent(new CustomEvent('rt-ready'));
  }

  put(buffer) {
    const img = new ImageData(new Uint8ClampedArray(buffer), this.width, this.height);
    this.pixels = img;
    this.ctx.putImageData(img, 0, 0);
  }

  readout(e) {
    if (!this.pixels || !this.hdr) return;
    const r = this.els.canvas.getBoundingClientRect();
    const x = Math.floor(((e.clientX - r.left) / r.width) * this.width);
    const y = Math.floor(((e.clientY - r.top) / r.height) * this.height);
    if (x < 0 || y < 0 || x >= this.width || y >= this.height) return;
    const i = y * this.width + x;
    const p = this.pixels.data;
    const h = this.hdr;
    this.els.pixel.textContent =
      `(${x}, ${y})  8-bit ${p[4 * i]} ${p[4 * i + 1]} ${p[4 * i + 2]}  ` +
      `linear ${fmt(h[3 * i])} ${fmt(h[3 * i + 1])} ${fmt(h[3 * i + 2])}`;
  }
}
