// The result view: the image at its real size or fitted to the window, the
// pixel under the cursor, previews while a job renders, and an exposure
// slider that re-tone-maps the float result in the browser.
//
// What a step of the slider costs decides how it feels, so (issue 17.7):
// - the image shows from image.png alone, and the slider is usable at once;
// - image.f32 (12 bytes a pixel: 51.8 MB at 2400x1800) is fetched only when
//   the slider is first touched, never for a job that is just looked at;
// - with WebGL2 a step is one draw call on a float texture (exposure-gl.js);
//   without it (or for an image larger than a texture) the worker tone-maps;
// - until the floats are in, the GPU works from the PNG with the tone map
//   undone (exact but where the PNG clips), so the first step answers at
//   once; the exact frame replaces it (canvas data-exact="true");
// - at 0 EV the canvas shows the server's PNG itself, and the worker checks
//   in the background that its float32 tone map reproduces that PNG exactly.
import { apiFetch, getPngPixels, ProblemError } from './api.js';
import { encodeChannel } from './tonemap.js';
import { ExposureGl } from './exposure-gl.js';

const fmt = (v) => (Number.isFinite(v) ? (Math.abs(v) >= 1000 ? v.toExponential(3) : v.toFixed(4)) : String(v));
const kMaxFloatBytes = 1 << 30;  // refuse to allocate more for one image.f32

export class Viewer {
  constructor(els) {
    this.els = els;
    this.ctx = els.canvas.getContext('2d', { willReadFrequently: true });
    this.seq = 0;          // bumps on every show()/clear()/preview: late answers are dropped
    this.status = null;    // the job whose result is shown
    this.hdr = null;       // Float32Array RGB, once fetched
    this.floats = null;    // Promise of the float data, from the first touch of the slider
    this.pixels = null;    // ImageData on the 2D canvas (the PNG or a preview)
    this.width = 0;
    this.height = 0;
    this.exposure = 0;
    this.curve = 'whitted';  // the tone map of the job's integrator (confirmed by the worker check)
    this.busy = false;     // a worker tone-map request is out (worker mode only)
    this.pending = null;   // the latest exposure asked for meanwhile
    this.gl = els.glCanvas ? ExposureGl.create(els.glCanvas) : null;
    this.mode = null;      // 'gl' | 'worker' once the float data is loaded
    this.worker = new Worker(new URL('./tonemap-worker.js', import.meta.url), { type: 'module' });
    this.worker.onmessage = (e) => this.onWorker(e.data);
    this.worker.onerror = (e) => {
      e.preventDefault();
      this.els.check.textContent = 'tone mapping failed: ' + (e.message || 'worker error');
    };

    const touch = () => this.touch();
    for (const ev of ['pointerdown', 'keydown', 'focus']) els.exposure.addEventListener(ev, touch);
    els.exposure.addEventListener('input', () => this.setExposure(Number(els.exposure.value)));
    els.exposureReset.addEventListener('click', () => {
      els.exposure.value = '0';
      this.setExposure(0);
    });
    els.fit.addEventListener('click', () => this.setFit(true));
    els.actual.addEventListener('click', () => this.setFit(false));
    for (const c of [els.canvas, els.glCanvas].filter(Boolean)) {
      c.addEventListener('mousemove', (e) => this.readout(e));
      c.addEventListener('mouseleave', () => {
        els.pixel.textContent = '';
      });
    }
    new ResizeObserver(() => {
      this.redrawGl();
      this.updateZoomLabel();
    }).observe(els.viewer);
    this.clear('The rendered image appears here.');
  }

  setFit(fit) {
    this.els.viewer.classList.toggle('fit', fit);
    this.els.viewer.classList.toggle('actual', !fit);
    this.els.fit.classList.toggle('on', fit);
    this.els.actual.classList.toggle('on', !fit);
    this.els.fit.setAttribute('aria-pressed', String(fit));
    this.els.actual.setAttribute('aria-pressed', String(!fit));
    this.redrawGl();
    this.updateZoomLabel();
  }

  /**
   * The WebGL canvas's size: the image's at 1:1; when fitted, the size it is
   * shown at (in device pixels), set as its CSS size too so it lays out as
   * the 2D canvas does.
   */
  glOut() {
    const w = this.width, h = this.height;
    const g = this.els.glCanvas;
    if (this.els.viewer.classList.contains('actual')) {
      g.style.width = `${w}px`;
      g.style.height = `${h}px`;
      return [w, h];
    }
    const vw = this.els.viewer.clientWidth || w;
    const vh = Math.max(1, window.innerHeight * 0.58);
    const scale = Math.min(1, vw / w, vh / h);
    const dpr = window.devicePixelRatio || 1;
    g.style.width = `${w * scale}px`;
    g.style.height = `${h * scale}px`;
    return [Math.max(1, Math.min(w, Math.round(w * scale * dpr))), Math.max(1, Math.min(h, Math.round(h * scale * dpr)))];
  }

  /** After a zoom or resize: the GPU frame again at the new size. */
  redrawGl() {
    if (!this.els.glCanvas || this.els.glCanvas.hidden || this.exposure === 0) return;
    if (this.mode === 'gl') this.gl.draw(this.exposure, this.curve, 'float', this.glOut());
    else if (this.gl?.pngKey === this.seq) this.gl.draw(this.exposure, this.curve, 'png', this.glOut());
  }

  /** The canvas on screen: the WebGL one while it shows an exposure, else the 2D one. */
  visible() {
    return this.els.glCanvas && !this.els.glCanvas.hidden ? this.els.glCanvas : this.els.canvas;
  }

  updateZoomLabel() {
    if (!this.width) return;
    const zoom = this.visible().clientWidth / this.width;
    this.els.size.textContent = `${this.width}×${this.height} · ${Math.round(zoom * 100)}%`;
  }

  resetExposure() {
    this.exposure = 0;
    this.pending = null;
    this.els.exposure.value = '0';
    this.els.exposureValue.textContent = '0.0';
  }

  dropFloats() {
    this.hdr = null;
    this.floats = null;
    this.mode = null;
    this.busy = false;
    this.gl?.unload();
    this.worker.postMessage({ type: 'clear' });
    const c = this.els.canvas;
    delete c.dataset.mismatches;
    delete c.dataset.integrator;
    delete c.dataset.floats;
  }

  setGlVisible(on) {
    if (!this.els.glCanvas) return;
    this.els.glCanvas.hidden = !on;
    this.els.canvas.hidden = on || !this.width;
    this.els.viewer.dataset.showing = on ? 'gl' : this.els.viewer.dataset.base ?? 'png';
  }

  clear(message) {
    ++this.seq;
    this.status = null;
    this.dropFloats();
    this.resetExposure();
    this.pixels = null;
    this.width = this.height = 0;
    const c = this.els.canvas;
    c.width = 0;
    c.height = 0;
    c.hidden = true;
    if (this.els.glCanvas) this.els.glCanvas.hidden = true;
    c.dataset.ready = 'false';
    delete c.dataset.job;
    delete c.dataset.exposure;
    delete c.dataset.preview;
    this.els.viewer.dataset.showing = 'none';
    this.els.empty.hidden = false;
    this.els.empty.textContent = message;
    this.els.size.textContent = '';
    this.els.pixel.textContent = '';
    this.els.check.textContent = '';
    this.els.exposure.disabled = true;
    this.els.exposureReset.disabled = true;
  }

  /** Puts decoded pixels on the 2D canvas and shows it. */
  paint(img, jobId) {
    const c = this.els.canvas;
    this.width = img.width;
    this.height = img.height;
    if (c.width !== img.width || c.height !== img.height) {
      c.width = img.width;
      c.height = img.height;
    }
    this.pixels = img;
    this.ctx.putImageData(img, 0, 0);
    c.dataset.job = jobId;
    this.els.empty.hidden = true;
    this.setGlVisible(false);
    c.hidden = false;
    this.updateZoomLabel();
  }

  /**
   * A preview of a running job (a decoded preview.png): shown as it is, with
   * no exposure (the float data of a preview is not served). Answers false
   * when the view moved on meanwhile.
   */
  showPreview(status, img, info) {
    if (this.status && this.status.id !== status.id) return false;
    if (!this.status) {
      ++this.seq;
      this.dropFloats();
      this.resetExposure();
      this.status = status;
    }
    this.els.viewer.dataset.base = 'preview';
    this.paint(img, status.id);
    const c = this.els.canvas;
    c.dataset.preview = String(info.pass ?? '');
    c.dataset.ready = 'false';
    this.els.exposure.disabled = true;
    this.els.exposureReset.disabled = true;
    this.els.check.textContent = info.samples != null ? `preview · ${info.samples} sample${info.samples === 1 ? '' : 's'} a pixel` : 'preview';
    return true;
  }

  /** Shows a succeeded job's result: the PNG at once; the floats wait for the slider. */
  async show(status) {
    const seq = ++this.seq;
    const c = this.els.canvas;
    const same = this.status?.id === status.id && !!this.hdr;
    if (!same) {
      this.dropFloats();
      this.resetExposure();  // a new job starts at the server's tone mapping (0 EV)
    }
    this.status = status;
    this.curve = status.integrator === 'flat' ? 'flat' : 'whitted';
    c.dataset.ready = 'false';
    if (!this.pixels || c.dataset.job !== status.id) {
      this.els.empty.hidden = false;
      this.els.empty.textContent = 'loading the result…';
    }
    let png;
    try {
      png = await getPngPixels(status);
    } catch (err) {
      if (seq === this.seq) this.clear(`could not load the result: ${err.message}`);
      return;
    }
    if (seq !== this.seq) return;
    this.els.viewer.dataset.base = 'png';
    delete c.dataset.preview;
    this.paint(png, status.id);
    this.els.exposure.disabled = false;
    this.els.exposureReset.disabled = false;
    if (!this.hdr) this.els.check.textContent = 'server PNG · the exposure slider loads the float data';
    if (this.gl && this.gl.fits(png.width, png.height) && this.gl.pngKey !== seq) {
      // after this frame: the PNG as a texture, for the first slider steps
      setTimeout(() => {
        if (seq !== this.seq || this.gl.pngKey === seq) return;
        try {
          // the stand-in frames are shown fitted: the PNG at that size is enough
          const [tw, th] = this.glOut();
          let src = png;
          if (tw < png.width) {
            src = new OffscreenCanvas(tw, th);
            src.getContext('2d').drawImage(this.els.canvas, 0, 0, tw, th);
          }
          this.gl.loadPng(seq, src, png.width, png.height);
        } catch (err) {
          this.els.check.textContent = `WebGL: ${err.message}`;
        }
      }, 0);
    }
    if (this.exposure !== 0) {
      this.setExposure(this.exposure);
      return;
    }
    this.ready(0);
  }

  /** The frame for exposure ev is on screen; exact: from the float data (or the PNG itself at 0 EV). */
  ready(ev, exact = true) {
    const c = this.els.canvas;
    c.dataset.exposure = String(ev);
    c.dataset.exact = String(exact);
    c.dataset.ready = 'true';
    c.dispatchEvent(new CustomEvent('rt-ready'));
  }

  /** The slider was touched: fetch the float data now (once per job). */
  touch() {
    if (!this.status || this.els.exposure.disabled || this.floats) return;
    const seq = this.seq;
    const status = this.status;
    performance.mark('rt-floats-asked');  // the phases of the first response, for the browser test's figures
    this.floats = this.fetchFloats(status).then((hdr) => {
      if (seq !== this.seq) return;
      performance.mark('rt-floats-fetched');
      this.loadFloats(hdr);
    }, (err) => {
      if (seq !== this.seq) return;
      this.floats = null;  // the next touch tries again
      this.els.check.textContent = `could not load the float data: ${err.message}`;
      if (this.exposure !== 0) {
        this.resetExposure();
        this.ready(0);
      }
    });
  }

  /** image.f32, read into one buffer with progress in the status line. */
  async fetchFloats(status) {
    const res = await apiFetch(status.links.f32);
    if (!res.ok) {
      let problem = null;
      try { problem = await res.json(); } catch { /* not JSON */ }
      throw new ProblemError(res.status, problem ?? { detail: `HTTP ${res.status}` }, res.headers);
    }
    const width = Number(res.headers.get('X-Image-Width')) || status.width;
    const height = Number(res.headers.get('X-Image-Height')) || status.height;
    const bytes = width * height * 12;
    if (!(bytes > 0) || bytes > kMaxFloatBytes) throw new Error(`image.f32 of ${width}×${height} is out of range`);
    // Float32Array reads the platform's byte order; the wire format is little-endian.
    if (new Uint8Array(new Uint16Array([1]).buffer)[0] !== 1) throw new Error('big-endian platform: image.f32 needs swapping');
    const buf = new Uint8Array(bytes);
    const reader = res.body.getReader();
    let got = 0;
    let shown = -1;
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      if (got + value.length > bytes) throw new Error(`image.f32 is longer than ${bytes} bytes`);
      buf.set(value, got);
      got += value.length;
      const pct = Math.floor((got / bytes) * 100);
      if (pct !== shown && pct % 10 === 0) {
        shown = pct;
        this.els.check.textContent = `loading the float data… ${pct}%`;
      }
    }
    if (got !== bytes) throw new Error(`image.f32 has ${got} bytes, expected ${bytes}`);
    return { width, height, data: new Float32Array(buf.buffer) };
  }

  loadFloats(hdr) {
    if (hdr.width !== this.width || hdr.height !== this.height) {
      this.els.check.textContent = `image.f32 is ${hdr.width}×${hdr.height}, the PNG ${this.width}×${this.height}`;
      return;
    }
    this.hdr = hdr.data;
    this.els.canvas.dataset.floats = 'true';
    this.mode = 'worker';
    if (this.gl && this.gl.fits(hdr.width, hdr.height)) {
      try {
        this.gl.load(hdr.width, hdr.height, hdr.data);
        performance.mark('rt-floats-uploaded');
        this.mode = 'gl';
      } catch (err) {
        this.els.check.textContent = `WebGL: ${err.message}; tone mapping in a worker`;
      }
    }
    this.els.viewer.dataset.mode = this.mode;
    // The worker checks the browser's tone map against the server's PNG (and
    // is the tone mapper itself without WebGL). It gets copies: this thread
    // keeps the floats for the pixel readout.
    const hdrCopy = hdr.data.slice().buffer;
    const pngCopy = this.pixels.data.slice().buffer;
    this.els.check.textContent = 'checking the browser tone map…';
    this.busy = this.mode === 'worker';
    this.worker.postMessage({ type: 'load', id: this.seq, hdr: hdrCopy, png: pngCopy, curve: this.curve }, [hdrCopy, pngCopy]);
    if (this.mode === 'gl' && this.exposure !== 0) this.setExposure(this.exposure);
  }

  setExposure(ev) {
    this.exposure = ev;
    this.els.exposureValue.textContent = (ev > 0 ? '+' : '') + ev.toFixed(1);
    if (!this.status || !this.pixels) return;
    const c = this.els.canvas;
    if (ev === 0) {
      // the server's own pixels
      this.pending = null;
      if (this.mode === 'worker' && this.busy) {
        this.pending = 0;
        return;
      }
      this.ctx.putImageData(this.pixels, 0, 0);
      this.setGlVisible(false);
      this.ready(0);
      return;
    }
    if (!this.hdr) {
      this.touch();  // setExposure(this.exposure) follows when the floats are in
      if (this.gl && this.gl.pngKey === this.seq) {
        this.gl.draw(ev, this.curve, 'png', this.glOut());
        if (!performance.getEntriesByName('rt-first-draw').length) performance.mark('rt-first-draw');
        this.setGlVisible(true);
        this.ready(ev, false);
      } else {
        c.dataset.ready = 'false';
      }
      return;
    }
    if (this.mode === 'gl') {
      this.gl.draw(ev, this.curve, 'float', this.glOut());
      if (!performance.getEntriesByName('rt-exact-draw').length) performance.mark('rt-exact-draw');
      this.setGlVisible(true);
      this.ready(ev);
      return;
    }
    if (this.busy) {
      this.pending = ev;
      return;
    }
    this.busy = true;
    c.dataset.ready = 'false';
    this.worker.postMessage({ type: 'expose', id: this.seq, exposure: ev });
  }

  onWorker(msg) {
    if (msg.id !== this.seq) return;  // an answer about an image no longer shown
    const c = this.els.canvas;
    if (msg.type === 'loaded') {
      const n = this.width * this.height;
      c.dataset.integrator = msg.integrator;
      c.dataset.mismatches = String(msg.mismatches);
      this.els.check.textContent = msg.mismatches === 0
        ? `${msg.integrator} tone map in the browser = server PNG (${n} px)${this.mode === 'gl' ? ' · exposure on the GPU' : ''}`
        : `browser tone map differs from the server PNG in ${msg.mismatches} of ${n} px`;
      if (msg.integrator !== this.curve) {
        this.curve = msg.integrator;
        if (this.mode === 'gl' && this.exposure !== 0) this.gl.draw(this.exposure, this.curve, 'float', this.glOut());
      }
      if (this.mode === 'gl') return;
      this.busy = false;
      const ev = this.pending ?? this.exposure;
      this.pending = null;
      this.setExposure(ev);
      return;
    }
    if (msg.type !== 'exposed') return;
    this.busy = false;
    if (this.pending !== null) {
      const ev = this.pending;
      this.pending = null;
      this.setExposure(ev);
      return;
    }
    if (msg.exposure !== this.exposure) return;
    const img = new ImageData(new Uint8ClampedArray(msg.rgba), this.width, this.height);
    this.ctx.putImageData(img, 0, 0);
    this.ready(msg.exposure);
  }

  readout(e) {
    if (!this.pixels) return;
    const r = e.currentTarget.getBoundingClientRect();
    const x = Math.floor(((e.clientX - r.left) / r.width) * this.width);
    const y = Math.floor(((e.clientY - r.top) / r.height) * this.height);
    if (x < 0 || y < 0 || x >= this.width || y >= this.height) return;
    const i = y * this.width + x;
    const h = this.hdr;
    let rgb;
    if (this.exposure !== 0 && h) {
      // what the server's tone map gives at this exposure (the GPU may differ by one level)
      const s = Math.fround(Math.pow(2, this.exposure));
      rgb = [0, 1, 2].map((k) => encodeChannel(Math.fround(h[3 * i + k] * s), this.curve));
    } else {
      const p = this.pixels.data;
      rgb = [p[4 * i], p[4 * i + 1], p[4 * i + 2]];
    }
    this.els.pixel.textContent = `(${x}, ${y})  8-bit ${rgb.join(' ')}  ` +
      (h ? `linear ${fmt(h[3 * i])} ${fmt(h[3 * i + 1])} ${fmt(h[3 * i + 2])}` : 'linear: touch the exposure slider to load');
  }
}
