// Comparison with a reference image: the file goes to POST /v1/jobs/{id}/compare,
// the metrics come back, and the views show render and reference side by side,
// with a wipe slider, or the server's diff image.
import { compareJob, currentToken, decodeImage, getBlob, ProblemError } from './api.js';

/** Decodes a binary (P6) or ASCII (P3) PPM into a PNG blob the page can show. */
export async function ppmToBlob(buf) {
  const bytes = new Uint8Array(buf);
  let pos = 0;
  const token = () => {
    for (;;) {
      while (pos < bytes.length && /\s/.test(String.fromCharCode(bytes[pos]))) ++pos;
      if (bytes[pos] === 35) { while (pos < bytes.length && bytes[pos] !== 10) ++pos; continue; }  // # comment
      break;
    }
    let t = '';
    while (pos < bytes.length && !/\s/.test(String.fromCharCode(bytes[pos]))) t += String.fromCharCode(bytes[pos++]);
    return t;
  };
  const magic = token();
  const w = Number(token()), h = Number(token()), max = Number(token());
  if ((magic !== 'P6' && magic !== 'P3') || !(w > 0) || !(h > 0) || !(max > 0 && max < 65536)) throw new Error('not a PPM image');
  const img = new ImageData(w, h);
  const d = img.data;
  const wide = max > 255;
  ++pos;  // the single whitespace after maxval
  for (let i = 0; i < w * h; ++i) {
    for (let c = 0; c < 3; ++c) {
      let v;
      if (magic === 'P3') v = Number(token());
      else if (wide) { v = (bytes[pos] << 8) | bytes[pos + 1]; pos += 2; }
      else v = bytes[pos++];
      d[4 * i + c] = Math.round((v * 255) / max);
    }
    d[4 * i + 3] = 255;
  }
  const c = new OffscreenCanvas(w, h);
  c.getContext('2d').putImageData(img, 0, 0);
  return c.convertToBlob({ type: 'image/png' });
}

const pct = (x) => (x * 100).toFixed(x > 0 && x < 0.001 ? 4 : 2) + ' %';

export class Compare {
  constructor(els) {
    this.els = els;
    this.job = null;
    this.refUrl = null;
    this.file = null;
    this.diffSeq = 0;
    const dz = els.dropzone;
    dz.addEventListener('dragover', (e) => {
      e.preventDefault();
      dz.classList.add('over');
    });
    dz.addEventListener('dragleave', () => dz.classList.remove('over'));
    dz.addEventListener('drop', (e) => {
      e.preventDefault();
      dz.classList.remove('over');
      const f = e.dataTransfer?.files?.[0];
      if (f) this.run(f);
    });
    els.file.addEventListener('change', () => {
      const f = els.file.files?.[0];
      if (f) this.run(f);
      els.file.value = '';  // choosing the same file again compares again
    });
    els.threshold.addEventListener('change', () => {
      if (this.file) this.run(this.file);
    });
    for (const b of els.viewButtons) b.addEventListener('click', () => this.setView(b.dataset.view));
    els.wipe.addEventListener('input', () => this.updateWipe());
    els.diffEnlarge.addEventListener('change', () => this.drawDiff());
    this.updateWipe();
    this.setJob(null);
  }

  /** The job whose result is compared; another job hides the last result. */
  setJob(status) {
    const changed = !this.job || !status || this.job.id !== status.id;
    this.job = status;
    const ok = status?.state === 'succeeded';
    this.els.dropzone.classList.toggle('disabled', !ok);
    this.els.file.disabled = !ok;
    if (changed) {
      this.els.result.hidden = true;
      this.diffPixels = null;
      ++this.diffSeq;
      this.file = null;
      this.message(ok ? '' : 'A finished render is needed to compare against.', 'muted');
    } else if (ok && !this.file) {
      this.message('');
    }
  }

  message(text, kind = 'error') {
    const m = this.els.message;
    m.hidden = !text;
    m.textContent = text;
    m.className = `message ${kind}`;
  }

  setView(view) {
    for (const b of this.els.viewButtons) {
      b.classList.toggle('on', b.dataset.view === view);
      b.setAttribute('aria-pressed', String(b.dataset.view === view));
    }
    this.els.side.hidden = view !== 'side';
    this.els.wipeView.hidden = view !== 'wipe';
    this.els.diffView.hidden = view !== 'diff';
    this.view = view;
  }

  updateWipe() {
    const v = Number(this.els.wipe.value);
    this.els.wipeRef.style.clipPath = `inset(0 0 0 ${v}%)`;
    this.els.wipeLine.style.left = `${v}%`;
  }

  async run(file) {
    const job = this.job;
    if (!job || job.state !== 'succeeded') {
      this.message('Render a scene first: the reference is compared with a finished render.');
      return;
    }
    this.file = file;
    const threshold = Math.max(0, Math.min(255, Math.round(Number(this.els.threshold.value) || 0)));
    this.message(`comparing with ${file.name}…`, 'muted');
    let r;
    try {
      r = await compareJob(job, file, threshold);
    } catch (err) {
      if (this.job !== job) return;
      this.els.result.hidden = true;
      if (err instanceof ProblemError && err.status === 422) {
        const p = err.problem;
        const sizes = p.reference_size && p.render_size
          ? ` (reference ${p.reference_size.join('×')}, render ${p.render_size.join('×')})` : '';
        this.message(`The sizes differ${sizes}: ${p.detail}`);
      } else {
        this.message(`Comparison failed: ${err.message}`);
      }
      return;
    }
    if (this.job !== job) return;
    this.message(`${file.name} compared with job ${job.id}`, 'ok');
    const e = this.els;
    e.mean.textContent = r.mean_abs_diff.toFixed(4);
    e.max.textContent = String(r.max_abs_diff);
    e.rmse.textContent = r.rmse.toFixed(4);
    e.psnr.textContent = r.psnr_db == null ? '∞ (identical)' : `${r.psnr_db.toFixed(2)} dB`;
    e.exact.textContent = pct(r.exact_share);
    e.thr.textContent = `> ${r.pixels_over.threshold}`;
    e.over.textContent = `${r.pixels_over.count} (${pct(r.pixels_over.share)})`;
    e.result.dataset.job = job.id;

    if (this.refUrl) URL.revokeObjectURL(this.refUrl);
    let refBlob = file;
    if (!/png$/i.test(file.type) && !/\.png$/i.test(file.name)) {
      try {
        refBlob = await ppmToBlob(await file.arrayBuffer());
      } catch {
        refBlob = null;
      }
    }
    this.refUrl = refBlob ? URL.createObjectURL(refBlob) : null;
    // fetched (with the API token, when there is one) and shown from blob: URLs
    if (this.renderUrl) URL.revokeObjectURL(this.renderUrl);
    this.renderUrl = null;
    try {
      const blob = await getBlob(job.links.png);
      if (this.job !== job) return;
      this.renderUrl = URL.createObjectURL(blob);
      e.cmpRender.src = this.renderUrl;
      e.wipeRender.src = this.renderUrl;
    } catch (err) {
      this.message(`could not load the render: ${err.message}`);
    }
    if (this.refUrl) {
      e.cmpRef.src = this.refUrl;
      e.wipeRef.src = this.refUrl;
    }
    e.result.hidden = false;
    this.setView(this.view ?? 'side');
    // diff.png changes with every comparison: a fresh query defeats the cache
    const seq = ++this.diffSeq;
    const diffUrl = `${r.diff}?n=${seq}`;
    try {
      const blob = await getBlob(diffUrl);
      if (seq !== this.diffSeq) return;
      if (this.diffUrl) URL.revokeObjectURL(this.diffUrl);
      this.diffUrl = URL.createObjectURL(blob);
      // the server's URL when it is open; with a token only the fetched copy opens
      e.diffLink.href = currentToken() ? this.diffUrl : diffUrl;
      const img = await decodeImage(blob);
      if (seq !== this.diffSeq) return;
      this.diffPixels = img;
      this.drawDiff();
    } catch (err) {
      if (seq === this.diffSeq) this.message(`could not load the diff image: ${err.message}`);
    }
  }

  /**
   * The server's diff image (black where equal, blue within the threshold, red
   * over it). A few differing pixels vanish when a 1920-wide image is shown
   * 600 wide, so "enlarge marks" draws each one as a square a few screen
   * pixels wide, over-threshold marks on top.
   */
  drawDiff() {
    const img = this.diffPixels;
    if (!img) return;
    const c = this.els.diffCanvas;
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.putImageData(img, 0, 0);
    c.dataset.ready = 'true';
    if (!this.els.diffEnlarge.checked) return;
    const k = Math.max(1, Math.ceil(img.width / 300));
    const d = img.data;
    const under = [];
    const over = [];
    for (let i = 0, n = img.width * img.height; i < n; ++i) {
      const r = d[4 * i], b = d[4 * i + 2];
      if (r) over.push(i);
      else if (b) under.push(i);
    }
    const h = Math.floor(k / 2);
    for (const [list, colour] of [[under, 'rgb(80, 120, 255)'], [over, 'rgb(255, 40, 40)']]) {
      ctx.fillStyle = colour;
      for (const i of list) ctx.fillRect((i % img.width) - h, Math.floor(i / img.width) - h, k, k);
    }
  }
}
