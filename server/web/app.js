// The rt-server frontend: write a scene, watch it render, compare it, keep a gallery.
// Plain ES modules served by rt-server itself; every request stays on this origin.
import * as api from './api.js';
import { Editor } from './editor.js';
import { lineOfPointer, indexJson } from './jsonlocate.js';
import { Viewer } from './viewer.js';
import { Compare } from './compare.js';
import { Gallery, formatMs, formatRate } from './gallery.js';
import { saveScene, loadScene, saveDraft, loadDraft } from './scenes.js';

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(['succeeded', 'failed', 'cancelled', 'gone']);

const state = {
  job: null,          // the status of the job shown
  events: null,       // its EventSource while it is queued or running
  runStart: null,     // performance.now() when it was seen running (client clock)
  timer: null,
  exampleName: null,  // the example the editor was loaded from, if any
};

// ---------------------------------------------------------------- editor

const cursorPos = $('cursor-pos');
let draftTimer = null;
const editor = new Editor({
  textarea: $('source'),
  gutter: $('gutter'),
  backdrop: $('backdrop'),
  notes: $('notes'),
  onChange: () => {
    clearTimeout(draftTimer);
    draftTimer = setTimeout(() => saveDraft({ source: editor.value, encoding: $('encoding').value, name: state.exampleName }), 300);
  },
  onCursor: (line, col) => {
    cursorPos.textContent = `Ln ${line}, Col ${col}`;
  },
});

/** 'text' or 'json': the menu's choice, or guessed from the first character. */
function encodingOf(source) {
  const choice = $('encoding').value;
  if (choice !== 'auto') return choice;
  return /^\s*[{[]/.test(source) ? 'json' : 'text';
}

function showSubmitMessage(text, kind = 'error') {
  const m = $('submit-message');
  m.hidden = !text;
  m.textContent = text;
  m.className = `message ${kind}`;
}

/**
 * Shows scene issues ({line} for text scenes, {path} JSON Pointers for JSON
 * scenes) at their lines in the editor and in the problem list.
 */
function showIssues(errors, warnings, source, encoding) {
  const index = encoding === 'json' ? indexJson(source) : null;
  const markers = [];
  const items = [];
  const add = (issue, severity) => {
    let line = Number(issue.line);
    let where;
    if (Number.isFinite(line) && line > 0) {
      where = `line ${line}`;
    } else if (typeof issue.path === 'string') {
      line = encoding === 'json' ? lineOfPointer(source, issue.path, issue.message, index) : 1;
      where = `${issue.path || '(root)'} · line ${line}`;
    } else {
      line = 1;
      where = 'scene';
    }
    markers.push({ line, message: issue.message, severity });
    items.push({ line, where, message: issue.message, severity, path: issue.path });
  };
  for (const e of errors ?? []) add(e, 'error');
  for (const w of warnings ?? []) add(w, 'warning');
  editor.setMarkers(markers);
  const list = $('problems');
  list.replaceChildren(
    ...items.map((it) => {
      const li = document.createElement('li');
      li.className = it.severity;
      li.dataset.line = String(it.line);
      if (it.path !== undefined) li.dataset.path = it.path;
      const b = document.createElement('button');
      b.type = 'button';
      b.innerHTML = '<span class="where"></span> <span class="msg"></span>';
      b.querySelector('.where').textContent = it.where;
      b.querySelector('.msg').textContent = it.message;
      b.addEventListener('click', () => editor.goToLine(it.line));
      li.appendChild(b);
      return li;
    }),
  );
}

// ---------------------------------------------------------------- examples

async function loadExamples() {
  const sel = $('examples');
  try {
    const examples = await api.listExamples();
    for (const ex of examples) {
      const o = document.createElement('option');
      o.value = ex.url;
      o.textContent = `${ex.name} (${ex.encoding === 'json' ? 'JSON' : 'text'})`;
      o.dataset.name = ex.name;
      o.dataset.encoding = ex.encoding;
      sel.appendChild(o);
    }
  } catch (err) {
    showSubmitMessage(`could not list the examples: ${err.message}`);
  }
}

$('examples').addEventListener('change', async (e) => {
  const sel = e.target;
  const opt = sel.selectedOptions[0];
  if (!opt || !opt.value) return;
  try {
    const text = await api.getExample(opt.value);
    state.exampleName = opt.dataset.name;
    $('encoding').value = 'auto';
    editor.value = text;
    $('problems').replaceChildren();
    showSubmitMessage(`loaded example ${opt.dataset.name}`, 'muted');
  } catch (err) {
    showSubmitMessage(`could not load ${opt.dataset.name}: ${err.message}`);
  }
  sel.value = '';
});

// ---------------------------------------------------------------- jobs

function closeEvents() {
  if (state.events) {
    state.events.close();
    state.events = null;
  }
}

function stopTimer() {
  clearInterval(state.timer);
  state.timer = null;
}

function setProgress(p) {
  const v = Math.max(0, Math.min(1, Number(p) || 0));
  $('progress').value = v;
  $('progress-label').textContent = `${Math.floor(v * 100 + 1e-9)}%`;
}

function tick() {
  if (state.runStart != null) $('elapsed').textContent = formatMs(performance.now() - state.runStart);
}

/** Updates the job bar from a status (a full one or a progress event merged into one). */
function applyStatus(st) {
  if (!state.job || st.id !== state.job.id) return;
  state.job = { ...state.job, ...st };
  const j = state.job;
  const badge = $('job-state');
  badge.textContent = j.state;
  badge.dataset.state = j.state;
  setProgress(j.state === 'succeeded' ? 1 : j.progress);
  $('job-id').textContent = j.id + (j.shared ? ' (shared result)' : '');
  $('cancel').disabled = !(j.state === 'queued' || j.state === 'running');
  if (j.state === 'running' && state.runStart == null) {
    // elapsed on this page's clock, from the server's start time when it is plausible
    const started = j.started_at ? Date.parse(j.started_at) : NaN;
    const ago = Date.now() - started;
    state.runStart = performance.now() - (Number.isFinite(ago) && ago >= 0 && ago < 864e5 ? ago : 0);
    if (!state.timer) state.timer = setInterval(tick, 200);
  }
  if (TERMINAL.has(j.state)) {
    stopTimer();
    $('elapsed').textContent = formatMs(j.render_ms);
    $('rays-per-s').textContent = j.rays && j.render_ms ? formatRate(j.rays / (j.render_ms / 1000)) : '—';
  } else {
    tick();
    $('rays-per-s').textContent = '—';
    $('viewer-empty').textContent = j.state === 'queued' ? 'Queued…' : `Rendering… ${$('progress-label').textContent}`;
  }
  const err = $('job-error');
  if (j.state === 'failed' || j.state === 'cancelled' || j.state === 'gone') {
    err.hidden = false;
    err.className = `message ${j.state === 'failed' ? 'error' : 'muted'}`;
    err.textContent = j.state === 'gone' ? `job ${j.id} is gone (deleted or evicted)`
      : `${j.state}${j.error ? ': ' + (j.error.detail || j.error.title) : ''}`;
  } else {
    err.hidden = true;
  }
  if (j.state !== 'gone') gallery.upsert(j);
}

function showDownloads(st) {
  const dl = $('downloads');
  dl.hidden = !st || st.state !== 'succeeded';
  if (dl.hidden) return;
  for (const f of ['png', 'pfm', 'f32', 'ppm']) {
    const a = $(`dl-${f}`);
    a.href = st.links[f];
    a.download = `${st.id}.${f}`;
  }
}

function finished(st) {
  closeEvents();
  compare.setJob(st);
  showDownloads(st);
  if (st.state === 'succeeded') viewer.show(st);
  else viewer.clear(st.state === 'cancelled' ? 'The render was cancelled.' : `No image: the job ${st.state}.`);
  gallery.refresh().catch(() => {});
}

/** Shows a job: subscribes to its event stream while it runs, loads its result when done. */
function openJob(st) {
  try { localStorage.setItem('rt.current', st.id); } catch { /* storage off: nothing to restore then */ }
  closeEvents();
  stopTimer();
  state.job = st;
  state.runStart = null;
  gallery.setCurrent(st.id);
  $('elapsed').textContent = '—';
  $('rays-per-s').textContent = '—';
  applyStatus(st);
  compare.setJob(st);
  showDownloads(st);
  if (TERMINAL.has(st.state)) {
    finished(st);
    return;
  }
  viewer.clear(st.state === 'queued' ? 'Queued…' : 'Rendering…');
  const es = new EventSource(st.links.events);
  state.events = es;
  const mine = () => state.events === es;
  es.addEventListener('state', (e) => {
    if (mine()) applyStatus(JSON.parse(e.data));
  });
  es.addEventListener('progress', (e) => {
    if (!mine()) return;
    const d = JSON.parse(e.data);
    applyStatus({ id: st.id, progress: d.progress, state: d.state });
  });
  es.addEventListener('done', (e) => {
    if (!mine()) return;
    es.close();  // the server ends the stream after done; do not let EventSource reconnect
    const d = JSON.parse(e.data);
    applyStatus({ ...d, id: st.id });
    finished(state.job);
  });
  es.addEventListener('error', () => {
    // EventSource reconnects by itself (resuming with Last-Event-ID); if it gave up, ask once.
    if (mine() && es.readyState === EventSource.CLOSED) {
      state.events = null;
      api.getJob(st.id).then((s) => {
        if (state.job?.id !== st.id) return;
        if (TERMINAL.has(s.state)) {
          applyStatus(s);
          finished(state.job);
        } else {
          openJob(s);
        }
      }).catch((err) => showSubmitMessage(`lost the job's event stream: ${err.message}`));
    }
  });
}

async function render() {
  const source = editor.value;
  if (!source.trim()) {
    showSubmitMessage('The scene is empty: pick an example or write one.');
    return;
  }
  const encoding = encodingOf(source);
  const btn = $('render');
  btn.disabled = true;
  showSubmitMessage('submitting…', 'muted');
  $('problems').replaceChildren();
  editor.clearMarkers();
  try {
    const st = await api.submitJob(source, encoding, { strict: $('strict').checked, blackAtLimit: $('black-limit').checked });
    saveScene(st.id, { source, encoding, name: state.exampleName });
    showSubmitMessage(st.warnings?.length
      ? `job ${st.id} accepted with ${st.warnings.length} warning${st.warnings.length > 1 ? 's' : ''}`
      : `job ${st.id} accepted`, st.warnings?.length ? 'warning' : 'ok');
    showIssues([], st.warnings, source, encoding);
    gallery.upsert(st);
    openJob(st);
  } catch (err) {
    if (err instanceof api.ProblemError) {
      const p = err.problem;
      if (err.status === 429) {
        const after = err.headers?.get('Retry-After');
        showSubmitMessage(`The render queue is full${after ? `: retry in ${after} s` : ''}.`);
      } else if (Array.isArray(p.errors) && p.errors.length) {
        const n = p.errors.length;
        showSubmitMessage(`${p.title || 'The scene is not valid'}: ${n} error${n > 1 ? 's' : ''}, nothing was rendered.`);
        showIssues(p.errors, p.warnings, source, encoding);
        const first = $('problems').querySelector('li.error');
        if (first) editor.goToLine(Number(first.dataset.line));
      } else {
        showSubmitMessage(`${p.title || 'Refused'} (${err.status}): ${p.detail || ''}`);
      }
    } else {
      showSubmitMessage(`could not submit: ${err.message}`);
    }
  } finally {
    btn.disabled = false;
  }
}

async function cancel() {
  if (!state.job) return;
  const id = state.job.id;
  $('cancel').disabled = true;
  try {
    const st = await api.cancelJob(id);
    applyStatus(st);  // the event stream brings "done" too
    if (TERMINAL.has(st.state) && state.job?.id === id) finished(state.job);
  } catch (err) {
    showSubmitMessage(`could not cancel: ${err.message}`);
    $('cancel').disabled = false;
  }
}

function reopen(st) {
  const saved = loadScene(st.id);
  if (saved) {
    state.exampleName = saved.name ?? null;
    $('encoding').value = saved.encoding === 'json' ? 'json' : 'text';
    editor.value = saved.source;
    $('problems').replaceChildren();
    showSubmitMessage(`reopened job ${st.id} and its scene${saved.name ? ` (${saved.name})` : ''}`, 'muted');
  } else {
    showSubmitMessage(`reopened job ${st.id}; its scene was not submitted from this browser, so it is not kept here`, 'muted');
  }
  // the list's status may be old: ask for the current one
  api.getJob(st.id).then(openJob).catch(() => openJob(st));
}

// ---------------------------------------------------------------- wiring

const viewer = new Viewer({
  canvas: $('canvas'),
  viewer: $('viewer'),
  empty: $('viewer-empty'),
  size: $('image-size'),
  pixel: $('pixel'),
  check: $('tonemap-check'),
  exposure: $('exposure'),
  exposureValue: $('exposure-value'),
  exposureReset: $('exposure-reset'),
  fit: $('fit'),
  actual: $('actual'),
});

const compare = new Compare({
  dropzone: $('dropzone'),
  file: $('reference-file'),
  threshold: $('threshold'),
  message: $('compare-message'),
  result: $('compare-result'),
  mean: $('m-mean'), max: $('m-max'), rmse: $('m-rmse'), psnr: $('m-psnr'),
  exact: $('m-exact'), thr: $('m-thr'), over: $('m-over'),
  viewButtons: [...document.querySelectorAll('#compare-result [data-view]')],
  side: $('cmp-side'), wipeView: $('cmp-wipe'), diffView: $('cmp-diff'),
  cmpRender: $('cmp-render'), cmpRef: $('cmp-ref'),
  wipe: $('wipe'), wipeRender: $('wipe-render'), wipeRef: $('wipe-ref'), wipeLine: $('wipe-line'),
  diffCanvas: $('diff-canvas'), diffEnlarge: $('diff-enlarge'), diffLink: $('diff-link'),
});

const gallery = new Gallery($('gallery'), { onOpen: reopen, hasScene: (id) => loadScene(id) != null });

$('render').addEventListener('click', render);
$('cancel').addEventListener('click', cancel);
$('gallery-refresh').addEventListener('click', () => gallery.refresh().catch((e) => showSubmitMessage(e.message)));
document.addEventListener('keydown', (e) => {
  if ((e.ctrlKey || e.metaKey) && e.key === 'Enter') {
    e.preventDefault();
    render();
  }
});
// Dropping an image anywhere but the drop zone must not navigate away from the page.
window.addEventListener('dragover', (e) => e.preventDefault());
window.addEventListener('drop', (e) => e.preventDefault());

async function start() {
  const draft = loadDraft();
  if (draft?.source) {
    state.exampleName = draft.name ?? null;
    if (['auto', 'text', 'json'].includes(draft.encoding)) $('encoding').value = draft.encoding;
    editor.value = draft.source;
  }
  api.health().then((ok) => {
    $('server-state').textContent = ok ? 'server ok' : 'server unhealthy';
    $('server-state').dataset.ok = String(ok);
  }).catch(() => {
    $('server-state').textContent = 'server unreachable';
    $('server-state').dataset.ok = 'false';
  });
  await Promise.all([loadExamples(), gallery.refresh().catch((e) => showSubmitMessage(`could not list jobs: ${e.message}`))]);
  // after a reload, show again the job this browser showed last (if the server still has it)
  let last = null;
  try { last = localStorage.getItem('rt.current'); } catch { /* ignore */ }
  const again = last && gallery.jobs.get(last);
  if (again) openJob(again);
  document.body.dataset.ready = 'true';
}

start();
