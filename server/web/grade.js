// The Grade view: grade candidate images against reference renders, as the
// course's bot does. Pick homework, count and seed (random scenes) or drop
// scene files, drop the candidate images (matched to cases by file name
// order), and watch the table fill in from the grading's event stream; a row
// opens the case's reference, candidate, diff and FLIP map side by side.
// Builds its own DOM inside <section id="grade">; the rest of the page does
// not know it is here. Requests go through api.js's apiFetch and the event
// stream through events.js, so they carry the API token of rt-server --token
// (an EventSource or an <img src> cannot); images are shown from blob: URLs then.
import { apiFetch, currentToken, getBlob } from './api.js';
import { JobEvents } from './events.js';

const root = document.getElementById('grade');

const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
};

const fmt = (v, digits) => (typeof v === 'number' ? v.toFixed(digits) : '—');

function build() {
  const homework = el('select', { id: 'grade-homework', 'aria-label': 'Homework' });
  for (const h of [1, 2, 3, 5]) homework.append(el('option', { value: String(h), text: `homework ${h}` }));
  homework.value = '2';
  const count = el('input', { id: 'grade-count', type: 'number', min: '1', max: '32', value: '2', class: 'num-input' });
  const seed = el('input', { id: 'grade-seed', type: 'number', min: '0', value: '1', class: 'num-input' });
  const scenes = el('input', { id: 'grade-scenes', type: 'file', multiple: '', accept: '.txt,.json,text/plain,application/json' });
  const images = el('input', { id: 'grade-images', type: 'file', multiple: '', accept: 'image/png,image/x-portable-pixmap,.png,.ppm' });
  const run = el('button', { id: 'grade-run', class: 'primary', text: 'Grade' });
  const message = el('div', { id: 'grade-message', class: 'message', role: 'alert' });
  message.hidden = true;
  const summary = el('p', { id: 'grade-summary', class: 'muted', 'data-state': 'none' });
  const table = el('table', { id: 'grade-table', class: 'metrics' });
  table.append(el('thead', {}, el('tr', {}, ...['case', 'scene', 'state', 'result', 'mean |Δ|', 'over', 'FLIP', 'reason']
    .map((h) => el('th', { text: h })))), el('tbody'));
  const detail = el('div', { id: 'grade-detail', class: 'cmp-view' });
  detail.hidden = true;
  root.append(
    el('h2', { text: 'Grade' }),
    el('div', { class: 'toolbar' },
      el('label', { class: 'field' }, 'Random scenes ', homework),
      el('label', { class: 'field' }, 'count ', count),
      el('label', { class: 'field' }, 'seed ', seed),
      el('label', { class: 'field', title: 'instead of random scenes: one scene file per case, in name order' }, 'or scenes ', scenes)),
    el('div', { class: 'toolbar' },
      el('label', { class: 'field', title: 'one image per case, in name order' }, 'Candidate images ', images), run),
    message, summary, table, detail);
  return { homework, count, seed, scenes, images, run, message, summary, table, detail };
}

const ui = root ? build() : null;
let stream = null;

function say(text, isError = false) {
  ui.message.hidden = !text;
  ui.message.textContent = text || '';
  ui.message.classList.toggle('error', isError);
}

const byName = (files) => [...files].sort((a, b) => a.name.localeCompare(b.name, undefined, { numeric: true }));

function sceneLabel(c) {
  const s = c.scene || {};
  if (s.source === 'random') return `hw ${s.homework} seed ${s.seed}`;
  return s.part ? s.part : 'inline';
}

function showDetail(g, c) {
  const d = ui.detail;
  d.replaceChildren();
  d.hidden = false;
  // Two columns: reference | candidate over diff | FLIP.
  Object.assign(d.style, { display: 'grid', gridTemplateColumns: 'repeat(2, minmax(0, 1fr))', gap: '8px' });
  d.dataset.case = String(c.index);
  const fig = (src, caption, id) => {
    const img = el('img', { id, alt: caption });
    if (!currentToken()) img.src = src;
    else getBlob(src).then((b) => { img.src = URL.createObjectURL(b); }, (e) => { img.alt = `${caption}: ${e.message}`; });
    img.style.maxWidth = '100%';
    return el('figure', {}, img, el('figcaption', { text: caption }));
  };
  const figs = [];
  if (c.reference_image) figs.push(fig(c.reference_image, 'reference', 'grade-ref'));
  if (c.candidate) figs.push(fig(c.candidate, 'candidate', 'grade-cand'));
  if (c.diff) figs.push(fig(c.diff, 'diff', 'grade-diff'));
  if (c.flip_map) figs.push(fig(c.flip_map, 'FLIP', 'grade-flip'));
  const title = el('p', { text: `case ${c.index}: ${c.reason ?? c.state}` });
  title.style.gridColumn = '1 / -1';
  d.append(title, ...figs);
}

function render(g) {
  const body = ui.table.tBodies[0];
  body.replaceChildren();
  for (const c of g.cases) {
    const result = c.passed === true ? 'pass' : c.passed === false ? 'FAIL' : c.state === 'not_graded' ? 'not graded' : '…';
    const tr = el('tr', { 'data-case': String(c.index), 'data-state': c.state, 'data-passed': String(c.passed) },
      el('td', { text: String(c.index) }), el('td', { text: sceneLabel(c) }), el('td', { text: c.state }),
      el('td', { text: result }), el('td', { text: fmt(c.mean_abs_diff, 3) }),
      el('td', { text: c.pixels_over ? (c.pixels_over.share * 100).toFixed(3) + ' %' : '—' }),
      el('td', { text: fmt(c.flip, 4) }), el('td', { text: c.reason ?? '' }));
    if (g.worst === c.index) tr.classList.add('worst');
    tr.style.cursor = 'pointer';
    tr.addEventListener('click', () => showDetail(g, c));
    body.append(tr);
  }
  ui.summary.dataset.state = g.state;
  ui.summary.dataset.worst = g.worst === null ? '' : String(g.worst);
  ui.summary.textContent = g.state === 'succeeded'
    ? `${g.passed ? 'passed' : 'failed'}: ${g.cases_passed} of ${g.cases_total} cases, score ${fmt(g.score, 2)}` +
      (g.worst === null ? '' : `, worst case ${g.worst}`)
    : `${g.state}: ${g.cases_done} of ${g.cases_total} cases done`;
}

async function grade() {
  say('');
  if (stream) stream.close();
  const images = byName(ui.images.files);
  const scenes = byName(ui.scenes.files);
  const n = scenes.length || Number(ui.count.value);
  if (!(n >= 1 && n <= 32)) return say('count must be from 1 to 32', true);
  if (images.length !== n) return say(`${n} case${n === 1 ? '' : 's'} but ${images.length} candidate image${images.length === 1 ? '' : 's'}`, true);
  const form = new FormData();
  if (!scenes.length) {
    const hw = Number(ui.homework.value), seed = Number(ui.seed.value);
    const cases = [];
    for (let i = 0; i < n; ++i) cases.push({ random: { homework: hw, seed: seed + i } });
    form.append('grading', new Blob([JSON.stringify({ cases })], { type: 'application/json' }), 'grading.json');
  } else {
    scenes.forEach((f, i) => form.append(`scene${i}`, f, f.name));
  }
  images.forEach((f, i) => form.append(`image${i}`, f, f.name));
  ui.run.disabled = true;
  try {
    const res = await apiFetch('/v1/gradings', { method: 'POST', body: form });
    const body = await res.json();
    if (!res.ok) return say(body.detail || `HTTP ${res.status}`, true);
    render(body);
    const update = (type) => (data) => {
      if (type === 'done') stream.close();
      const g = JSON.parse(data);
      if (g.cases) render(g);
    };
    stream = new JobEvents(`/v1/gradings/${encodeURIComponent(body.id)}/events`, {
      progress: update('progress'),
      done: update('done'),
      error: (err, fatal) => { if (fatal) say(`lost the grading's event stream: ${err.message}`, true); },
    });
  } catch (e) {
    say(String(e.message || e), true);
  } finally {
    ui.run.disabled = false;
  }
}

if (ui) ui.run.addEventListener('click', grade);
