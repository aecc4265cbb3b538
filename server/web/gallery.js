// Recent jobs, from the server's job list (GET /v1/jobs, newest first), so the
// gallery survives a reload. A card shows a thumbnail (thumb.png, at most
// 256 px, or image.png from a server without that route), its state and
// timings; clicking it reopens the job and, when this browser submitted it,
// its scene. Thumbnails are fetched (with the API token, when there is one)
// when their card scrolls into view, and shown from blob: URLs.
import { listJobs, getThumbnail } from './api.js';

export function formatMs(ms) {
  if (ms == null || !Number.isFinite(ms)) return '—';
  if (ms < 1000) return `${Math.round(ms)} ms`;
  if (ms < 60000) return `${(ms / 1000).toFixed(ms < 10000 ? 2 : 1)} s`;
  const m = Math.floor(ms / 60000);
  return `${m} min ${Math.round((ms - m * 60000) / 1000)} s`;
}

export function formatRate(perSecond) {
  if (!Number.isFinite(perSecond) || perSecond <= 0) return '—';
  const units = [[1e9, 'G'], [1e6, 'M'], [1e3, 'k']];
  for (const [u, s] of units) if (perSecond >= u) return `${(perSecond / u).toFixed(2)} ${s}`;
  return perSecond.toFixed(0);
}

export class Gallery {
  constructor(list, { onOpen, hasScene }) {
    this.list = list;
    this.onOpen = onOpen;
    this.hasScene = hasScene;
    this.current = null;
    this.jobs = new Map();
    this.cards = new Map();
    this.seen = new IntersectionObserver((entries) => {
      for (const e of entries) {
        if (!e.isIntersecting) continue;
        this.seen.unobserve(e.target);
        this.loadThumb(e.target);
      }
    }, { rootMargin: '200px' });
  }

  async refresh() {
    const jobs = await listJobs(30);
    this.jobs = new Map(jobs.map((j) => [j.id, j]));
    const frag = document.createDocumentFragment();
    const cards = new Map();
    for (const j of jobs) {
      const card = this.cards.get(j.id) ?? this.makeCard(j);
      this.fill(card, j);
      cards.set(j.id, card);
      frag.appendChild(card);
    }
    for (const [id, card] of this.cards) if (!cards.has(id)) this.drop(card);
    this.cards = cards;
    this.list.replaceChildren(frag);
    if (!jobs.length) {
      const li = document.createElement('li');
      li.className = 'empty muted';
      li.textContent = 'No jobs yet.';
      this.list.appendChild(li);
    }
    this.setCurrent(this.current);
  }

  /** Shows a status that arrived from a submission or an event stream. */
  upsert(status) {
    const old = this.jobs.get(status.id);
    const merged = { ...(old ?? {}), ...status };
    this.jobs.set(status.id, merged);
    let card = this.cards.get(status.id);
    if (!card) {
      card = this.makeCard(merged);
      this.cards.set(status.id, card);
      this.list.querySelector('.empty')?.remove();
      this.list.prepend(card);
    }
    this.fill(card, merged);
  }

  setCurrent(id) {
    this.current = id;
    for (const [cid, card] of this.cards) card.classList.toggle('current', cid === id);
  }

  makeCard(j) {
    const li = document.createElement('li');
    li.className = 'card';
    li.dataset.id = j.id;
    const b = document.createElement('button');
    b.type = 'button';
    b.innerHTML = '<span class="thumb"></span><span class="meta"><span class="state-badge"></span>' +
      '<span class="size num"></span><span class="time num"></span><span class="when muted"></span>' +
      '<span class="id mono muted"></span></span>';
    b.addEventListener('click', () => this.onOpen(this.jobs.get(li.dataset.id) ?? j));
    li.appendChild(b);
    return li;
  }

  drop(card) {
    this.seen.unobserve(card);
    const img = card.querySelector('.thumb img');
    if (img?.src.startsWith('blob:')) URL.revokeObjectURL(img.src);
  }

  async loadThumb(card) {
    const j = this.jobs.get(card.dataset.id);
    const thumb = card.querySelector('.thumb');
    if (!j || j.state !== 'succeeded' || thumb.querySelector('img')) return;
    try {
      const blob = await getThumbnail(j);
      if (this.cards.get(j.id) !== card || thumb.querySelector('img')) return;
      const img = document.createElement('img');
      img.alt = `job ${j.id}`;
      img.src = URL.createObjectURL(blob);
      thumb.replaceChildren(img);
    } catch {
      thumb.textContent = 'result gone';
    }
  }

  fill(card, j) {
    card.dataset.state = j.state;
    const thumb = card.querySelector('.thumb');
    if (j.state === 'succeeded') {
      if (!thumb.querySelector('img') && !card.dataset.thumb) {
        card.dataset.thumb = 'wanted';
        thumb.textContent = '';
        this.seen.observe(card);
      }
    } else {
      thumb.textContent = j.state === 'running' ? `${Math.floor((j.progress ?? 0) * 100)} %` : j.state;
    }
    const badge = card.querySelector('.state-badge');
    badge.textContent = j.state;
    badge.dataset.state = j.state;
    card.querySelector('.size').textContent = `${j.width}×${j.height}`;
    const rate = j.rays && j.render_ms ? ` · ${formatRate(j.rays / (j.render_ms / 1000))} rays/s` : '';
    card.querySelector('.time').textContent = j.render_ms != null ? `${formatMs(j.render_ms)}${rate}` : '';
    const when = j.created_at ? new Date(j.created_at) : null;
    card.querySelector('.when').textContent = when && !Number.isNaN(+when) ? when.toLocaleString() : '';
    card.querySelector('.id').textContent = j.id + (j.shared ? ' · shared' : '') + (this.hasScene(j.id) ? '' : ' · no scene');
    card.title = this.hasScene(j.id) ? 'open this job and its scene' : 'open this job (its scene was not submitted from this browser)';
  }
}
