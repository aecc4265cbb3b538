// The rt-server frontend: write a scene, watch it render, compare it, keep a gallery.
// Plain ES modules served by rt-server itself; every request stays on this origin.
import * as api from './api.js';
import { Editor } from './editor.js';
import { lineOfPointer, indexJson } from './jsonlocate.js';
import { Viewer } from './viewer.js';
import { JobEvents } from './events.js';
import { Compare } from './compare.js';
import { Gallery, formatMs, formatRate } from './gallery.js';
import { saveScene, loadScene, saveDraft, loadDraft } from './scenes.js';

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(['succeeded', 'failed', 'cancelled', 'gone']);

const state = {
  job: null,          // the status of the job shown
  events: null,       // its JobEvents stream while it is queued or running
  runStart: null,     // performance.now() when it was seen running (client clock)
  timer: null,
  exampleName: null,  // the example the editor was loaded from, if any
  editorJob: null,    // the job whose scene the editor holds (submitted or reopened), if any
  editorEdited: false,  // the editor text changed since editorJob's scene was put there
  cancelledHere: null,  // the job this page's Cancel button cancelled
  preview: { wanted: null, busy: false, shown: 0, samples: null },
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
    if (state.editorJob && !state.editorEdited && editor && editor.value !== state.editorSource) {
      state.editorEdited = true;
      updateLink();
    }
    clearTimeout(draftTimer);
    draftTimer = setTimeout(() => saveDraft({ source: editor.value, encoding: $('encoding').value, name: state.exampleName, job: state.editorJob, edited: state.editorEdited }), 300);
  },
  onCursor: (line, col) => {
    cursorPos.textContent = `Ln ${line}, Col ${col}`;
  },
});

/** 'text' or 'json': the menu's choice, or guessed from the first character. */
function encodingOf(source) {
  const choice = $('encoding').value;
  if (choice !== 'auto') return choice;
  if (!/^\s*[{[]/.test(source)) return 'text';
  // A glTF's JSON has an "asset" (its version); a JSON scene never does.
  return /^\s*\{[\s\S]*"asset"\s*:/.test(source) ? 'gltf' : 'json';
}

/** The glTF image size fields (a glTF has none of its own): 640×480 when empty. */
function gltfSize() {
  const size = {};
  for (const [key, id, fallback] of [['width', 'gltf-width', 640], ['height', 'gltf-height', 480]]) {
    const raw = $(id).value.trim();
    const n = raw ? Number(raw) : fallback;
    if (!Number.isInteger(n) || n < 1) return { error: `The glTF ${key} must be a whole number of at least 1 (got "${raw}").` };
    size[key] = n;
  }
  return size;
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
  const json = encoding === 'json' || encoding === 'gltf';
  const index = json ? indexJson(source) : null;
  const markers = [];
  const items = [];
  const add = (issue, severity) => {
    let line = Number(issue.line);
    let where;
    if (Number.isFinite(line) && line > 0) {
      where = `line ${line}`;
    } else if (typeof issue.path === 'string') {
      line = json ? lineOfPointer(source, issue.path, issue.message, index) : 1;
      where = `${issue.path || '(root)'} · line ${line}`;
    } else {
      // A scene-wide issue (a command the scene lacks altogether): no line
      // of the text is to blame, so none is marked (issue 17.4).
      line = 0;
      where = 'scene';
    }
    if (line > 0) markers.push({ line, message: issue.message, severity });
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
      if (it.line > 0) b.addEventListener('click', () => editor.goToLine(it.line));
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
      o.textContent = `${ex.name} (${ex.encoding === 'json' ? 'JSON' : ex.encoding === 'gltf' ? 'glTF' : 'text'})`;
      o.dataset.name = ex.name;
      o.dataset.encoding = ex.encoding;
      sel.appendChild(o);
    }
  } catch (err) {
    showLoadError('the examples', err);
  }
}

/** A list that did not load: a missing token said as such, anything else as it is. */
function showLoadError(what, err) {
  if (err instanceof api.ProblemError && err.status === 401) updateTokenState('refused');
  else showSubmitMessage(`could not list ${what}: ${err.message}`);
}

$('examples').addEventListener('change', async (e) => {
  const sel = e.target;
  const opt = sel.selectedOptions[0];
  if (!opt || !opt.value) return;
  try {
    const text = await api.getExample(opt.value);
    state.exampleName = opt.dataset.name;
    $('encoding').value = 'auto';
    setEditor(text, null);
    $('problems').replaceChildren();
    showSubmitMessage(`loaded example ${opt.dataset.name}`, 'muted');
  } catch (err) {
    showSubmitMessage(`could not load ${opt.dataset.name}: ${err.message}`);
  }
  showExampleInMenu();
});

/** The menu shows the example the editor was loaded from (kept across reloads in the draft). */
function showExampleInMenu() {
  const sel = $('examples');
  const opt = [...sel.options].find((o) => o.value && o.dataset.name === state.exampleName);
  sel.value = opt ? opt.value : '';
}

// ---------------------------------------------------------------- editor <-> image

/** Puts a scene in the editor; jobId: the job it is the scene of, or null. */
function setEditor(source, jobId) {
  state.editorJob = jobId;
  state.editorSource = source;
  state.editorEdited = false;
  editor.value = source;
  clearTimeout(draftTimer);  // saved at once: a reload right after keeps which job's scene this is
  saveDraft({ source, encoding: $('encoding').value, name: state.exampleName, job: jobId, edited: false });
  updateLink();
}

/**
 * Says which job is on screen and whether the editor holds its scene, so that
 * editor and image never silently disagree (issue 17.8).
 */
function updateLink() {
  const j = state.job;
  const shown = $('on-screen');
  const link = $('editor-link');
  const same = j && state.editorJob === j.id;
  let kind;
  if (!j) {
    kind = 'none';
    shown.textContent = state.submitFailed ? 'Nothing on screen: the last submit was refused.' : 'Nothing on screen.';
    link.textContent = '';
  } else if (same && !state.editorEdited) {
    kind = 'same';
    shown.textContent = `On screen: job ${j.id}, rendered from the scene in the editor.`;
    link.textContent = `Editor: the scene of job ${j.id}.`;
  } else if (same) {
    kind = 'edited';
    shown.textContent = `On screen: job ${j.id}; the editor has changed since (render again to see the changes).`;
    link.textContent = `Editor: the scene of job ${j.id}, edited since.`;
  } else {
    kind = 'other';
    shown.textContent = `On screen: job ${j.id}; its scene is not in the editor.`;
    link.textContent = loadScene(j.id) ? `Editor: not the scene of job ${j.id}.`
      : `Editor: not the scene of job ${j.id} (it was not submitted from this browser, and the server does not return scenes).`;
  }
  shown.dataset.job = j?.id ?? '';
  link.dataset.link = kind;
  shown.dataset.link = kind;
}

// ---------------------------------------------------------------- jobs

function closeEvents() {
  if (state.events) {
    state.events.close();
    state.events = null;
  }
  state.preview.wanted = null;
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
  if (state.runStart == null) return;
  const ms = performance.now() - state.runStart;
  $('elapsed').textContent = formatMs(ms);
  // time left from the share done so far (progress events, or samples of the passes)
  const j = state.job;
  let done = Number(j?.progress);
  const total = Number(j?.samples);
  const so = state.preview.samples ?? (Number.isFinite(Number(j?.samples_done)) ? Number(j.samples_done) : null);
  if (!(done > 0) && so != null && total > 0) done = so / total;
  const eta = $('eta');
  $('eta-stat').hidden = false;
  eta.textContent = done > 0.01 && done < 1 && ms > 300 ? `≈ ${formatMs((ms * (1 - done)) / done)}` : '—';
}

function showSamples() {
  const j = state.job;
  const so = state.preview.samples ?? (j && Number.isFinite(Number(j.samples_done)) ? Number(j.samples_done) : null);
  const total = j && Number(j.samples) > 0 ? Number(j.samples) : null;
  $('samples-stat').hidden = so == null && total == null;
  $('samples-done').textContent = so == null ? (total == null ? '—' : `0 / ${total}`) : total == null ? String(so) : `${so} / ${total}`;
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
  showSamples();
  if (TERMINAL.has(j.state)) $('eta-stat').hidden = true;
  const err = $('job-error');
  if (j.state === 'failed' || j.state === 'cancelled' || j.state === 'gone') {
    err.hidden = false;
    err.className = `message ${j.state === 'failed' ? 'error' : 'muted'}`;
    if (j.state === 'gone') err.textContent = `job ${j.id} is gone (deleted or evicted)`;
    // the server's detail ("cancelled by a DELETE request") speaks HTTP: say it as the user did it
    else if (j.state === 'cancelled') err.textContent = state.cancelledHere === j.id ? 'Cancelled.' : 'Cancelled (by a request from elsewhere).';
    else err.textContent = `Failed${j.error ? ': ' + (j.error.detail || j.error.title) : ''}`;
  } else {
    err.hidden = true;
  }
  if (j.state !== 'gone') gallery.upsert(j);
  updateLink();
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

// With an API token a plain link cannot download (it sends no Authorization
// header): fetch the file with the token and save it from a blob: URL.
for (const f of ['png', 'pfm', 'f32', 'ppm']) {
  $(`dl-${f}`).addEventListener('click', async (e) => {
    if (!api.currentToken()) return;  // an open server: the link as it is
    e.preventDefault();
    const a = e.currentTarget;
    try {
      const blob = await api.getBlob(a.getAttribute('href'));
      const url = URL.createObjectURL(blob);
      const tmp = document.createElement('a');
      tmp.href = url;
      tmp.download = a.download;
      document.body.appendChild(tmp);
      tmp.click();
      tmp.remove();
      setTimeout(() => URL.revokeObjectURL(url), 60000);
    } catch (err) {
      showSubmitMessage(`could not download ${a.download}: ${err.message}`);
    }
  });
}

function finished(st) {
  closeEvents();
  compare.setJob(st);
  showDownloads(st);
  if (st.state === 'succeeded') viewer.show(st);
  else viewer.clear(st.state === 'cancelled' ? 'The render was cancelled.' : `No image: the job ${st.state}.`);
  gallery.refresh().catch(() => {});
}

/** A preview event: fetch its image, never more than one fetch at a time, newest wins. */
function onPreview(st, d) {
  state.preview.wanted = d;
  if (Number.isFinite(Number(d.samples))) state.preview.samples = Number(d.samples);
  showSamples();
  if (state.preview.busy) return;
  state.preview.busy = true;
  (async () => {
    while (state.preview.wanted && state.job?.id === st.id && !TERMINAL.has(state.job.state)) {
      const want = state.preview.wanted;
      state.preview.wanted = null;
      try {
        const img = await api.decodeImage(await api.getBlob(want.url));
        if (state.job?.id !== st.id || TERMINAL.has(state.job.state)) break;
        if (viewer.showPreview(state.job, img, want)) {
          ++state.preview.shown;
          $('viewer').dataset.previews = String(state.preview.shown);
        }
      } catch {
        // a preview that is gone (the job finished meanwhile) is not worth a message
      }
    }
    state.preview.busy = false;
  })();
}

/** Shows a job: subscribes to its event stream while it runs, loads its result when done. */
function openJob(st) {
  try { localStorage.setItem('rt.current', st.id); } catch { /* storage off: nothing to restore then */ }
  closeEvents();
  stopTimer();
  state.job = st;
  state.runStart = null;
  state.submitFailed = false;
  state.preview = { wanted: null, busy: false, shown: 0, samples: null };
  $('viewer').dataset.previews = '0';
  $('eta-stat').hidden = true;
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
  let es = null;
  const mine = () => state.events === es;
  const parse = (data) => {
    try { return JSON.parse(data); } catch { return null; }
  };
  es = new JobEvents(st.links.events, {
    state: (data) => {
      const d = parse(data);
      if (mine() && d) applyStatus(d);
    },
    progress: (data) => {
      const d = parse(data);
      if (!mine() || !d) return;
      const { state: s, progress, ...rest } = d;
      applyStatus({ ...rest, id: st.id, progress, state: s });
    },
    preview: (data) => {
      const d = parse(data);
      if (mine() && d && typeof d.url === 'string') onPreview(st, d);
    },
    done: (data) => {
      if (!mine()) return;
      es.close();  // the server ends the stream after done
      const d = parse(data) ?? {};
      applyStatus({ ...d, id: st.id });
      finished(state.job);
    },
    error: (err, fatal) => {
      // JobEvents reconnects by itself (resuming with Last-Event-ID); if it gave up, ask once.
      if (!mine() || !fatal) return;
      state.events = null;
      api.getJob(st.id).then((s) => {
        if (state.job?.id !== st.id) return;
        if (TERMINAL.has(s.state)) {
          applyStatus(s);
          finished(state.job);
        } else {
          openJob(s);
        }
      }).catch((e) => showSubmitMessage(`lost the job's event stream: ${e.message}`));
    },
  });
  state.events = es;
}

/** After a refused submit: no job on screen, so no old image beside the new scene. */
function showNoJob() {
  try { localStorage.removeItem('rt.current'); } catch { /* ignore */ }
  closeEvents();
  stopTimer();
  state.job = null;
  state.runStart = null;
  state.submitFailed = true;
  gallery.setCurrent(null);
  const badge = $('job-state');
  badge.textContent = 'no job';
  badge.dataset.state = 'none';
  setProgress(0);
  $('elapsed').textContent = '—';
  $('rays-per-s').textContent = '—';
  $('samples-stat').hidden = true;
  $('eta-stat').hidden = true;
  $('job-id').textContent = '';
  $('job-error').hidden = true;
  $('cancel').disabled = true;
  compare.setJob(null);
  showDownloads(null);
  viewer.clear('Nothing rendered: the scene was not accepted.');
  updateLink();
}

/** The samples field: empty for the scene's own, else a whole number >= 1. */
function samplesOption() {
  const raw = $('samples').value.trim();
  if (!raw) return { value: null };
  const n = Number(raw);
  if (!Number.isInteger(n) || n < 1) return { error: `Samples must be a whole number of at least 1 (got "${raw}").` };
  return { value: n };
}

async function render() {
  const source = editor.value;
  if (!source.trim()) {
    showSubmitMessage('The scene is empty: pick an example or write one.');
    return;
  }
  const encoding = encodingOf(source);
  const samples = samplesOption();
  if (samples.error) {
    showSubmitMessage(samples.error);
    $('samples').focus();
    return;
  }
  const size = encoding === 'gltf' ? gltfSize() : {};
  if (size.error) {
    showSubmitMessage(size.error);
    return;
  }
  const btn = $('render');
  btn.disabled = true;
  showSubmitMessage('submitting…', 'muted');
  $('problems').replaceChildren();
  editor.clearMarkers();
  try {
    const st = encoding === 'gltf'
      ? await api.submitGltf(source, { binary: false, ...size, samples: samples.value, blackAtLimit: $('black-limit').checked })
      : await api.submitJob(source, encoding, { strict: $('strict').checked, blackAtLimit: $('black-limit').checked, samples: samples.value });
    saveScene(st.id, { source, encoding, name: state.exampleName });
    state.editorJob = st.id;
    state.editorSource = source;
    state.editorEdited = editor.value !== source;
    clearTimeout(draftTimer);
    saveDraft({ source: editor.value, encoding: $('encoding').value, name: state.exampleName, job: st.id, edited: state.editorEdited });
    showSubmitMessage(st.warnings?.length
      ? `job ${st.id} accepted with ${st.warnings.length} warning${st.warnings.length > 1 ? 's' : ''}`
      : `job ${st.id} accepted`, st.warnings?.length ? 'warning' : 'ok');
    showIssues([], st.warnings, source, encoding);
    gallery.upsert(st);
    openJob(st);
  } catch (err) {
    // The scene itself was refused (400, 413, 415, 422): no job, so the old
    // image must not stay beside it. A full queue (429), an unavailable server
    // (5xx) or a missing token leave the job shown as it is: it is still
    // there, and the editor line says the editor changed since.
    if (err instanceof api.ProblemError && err.status >= 400 && err.status < 500 && err.status !== 429 && err.status !== 401) showNoJob();
    else updateLink();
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
      } else if (err.status === 401) {
        showSubmitMessage('Not rendered: the server needs an API token (use the "API token" button above).');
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

/**
 * A dropped glTF file. A .gltf is JSON: it goes into the editor (its errors
 * then point at lines) and renders from there. A .glb is binary: it renders
 * as it is, its problems listed by their glTF JSON pointer.
 */
async function renderDroppedFile(file) {
  const name = file.name.toLowerCase();
  const head = new Uint8Array(await file.slice(0, 4).arrayBuffer());
  const glb = name.endsWith('.glb') || String.fromCharCode(...head) === 'glTF';
  if (!glb) {
    const text = await file.text();
    state.exampleName = null;
    $('encoding').value = name.endsWith('.gltf') ? 'gltf' : 'auto';
    setEditor(text, null);
    showExampleInMenu();
    await render();
    return;
  }
  const samples = samplesOption();
  const size = gltfSize();
  if (samples.error || size.error) {
    showSubmitMessage(samples.error ?? size.error);
    return;
  }
  showSubmitMessage(`submitting ${file.name}…`, 'muted');
  $('problems').replaceChildren();
  editor.clearMarkers();
  try {
    const st = await api.submitGltf(file, { binary: true, ...size, samples: samples.value, blackAtLimit: $('black-limit').checked });
    showSubmitMessage(`job ${st.id} accepted: ${file.name}${st.warnings?.length ? ` with ${st.warnings.length} warning${st.warnings.length > 1 ? 's' : ''}` : ''}`,
      st.warnings?.length ? 'warning' : 'ok');
    showIssues([], st.warnings, '', 'gltf');
    gallery.upsert(st);
    openJob(st);
  } catch (err) {
    if (err instanceof api.ProblemError) {
      if (err.status >= 400 && err.status < 500 && err.status !== 429 && err.status !== 401) showNoJob();
      const p = err.problem;
      showSubmitMessage(`${file.name}: ${p.title || 'refused'} (${err.status}): ${p.detail || ''}`);
      if (Array.isArray(p.errors)) showIssues(p.errors, p.warnings, '', 'gltf');
    } else {
      showSubmitMessage(`could not submit ${file.name}: ${err.message}`);
    }
  }
}

async function cancel() {
  if (!state.job) return;
  const id = state.job.id;
  $('cancel').disabled = true;
  state.cancelledHere = id;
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
    $('encoding').value = saved.encoding === 'json' || saved.encoding === 'gltf' ? saved.encoding : 'text';
    setEditor(saved.source, st.id);
    showExampleInMenu();
    $('problems').replaceChildren();
    editor.clearMarkers();
    showSubmitMessage(`reopened job ${st.id} and its scene${saved.name ? ` (${saved.name})` : ''}`, 'muted');
  } else {
    showSubmitMessage(`reopened job ${st.id}: its scene is not in the editor (it was not submitted from this browser, and the server does not return scenes)`, 'warning');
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
  glCanvas: $('gl-canvas'),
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
$('token-button').addEventListener('click', async () => {
  const t = await askToken('change');
  if (t) {
    api.setToken(t);
    await reloadLists();
  }
});
$('cancel').addEventListener('click', cancel);
$('gallery-refresh').addEventListener('click', () => gallery.refresh().catch((e) => showSubmitMessage(e.message)));
document.addEventListener('keydown', (e) => {
  if ((e.ctrlKey || e.metaKey) && e.key === 'Enter') {
    e.preventDefault();
    render();
  }
});
// A .glb / .gltf dropped on the scene editor renders (renderDroppedFile).
const editorPanel = document.querySelector('.editor-panel');
editorPanel.addEventListener('dragover', (e) => {
  e.preventDefault();
  editorPanel.classList.add('drag-over');
});
editorPanel.addEventListener('dragleave', () => editorPanel.classList.remove('drag-over'));
editorPanel.addEventListener('drop', (e) => {
  e.preventDefault();
  e.stopPropagation();
  editorPanel.classList.remove('drag-over');
  const file = e.dataTransfer?.files?.[0];
  if (file) renderDroppedFile(file).catch((err) => showSubmitMessage(`could not read ${file.name}: ${err.message}`));
});
// Dropping an image anywhere but the drop zone must not navigate away from the page.
window.addEventListener('dragover', (e) => e.preventDefault());
window.addEventListener('drop', (e) => e.preventDefault());

// ---------------------------------------------------------------- the API token (rt-server --token)

let tokenAsk = null;
/**
 * Asks for the token in a dialog. reason: 'missing' (the server answered 401
 * to a request without one), 'wrong' (it refused the one given), 'change'.
 * Answers the token, or null when the user cancels.
 */
function askToken(reason, problem) {
  if (tokenAsk) return tokenAsk;
  const dlg = $('token-dialog');
  const input = $('token-input');
  const why = $('token-reason');
  why.className = `message ${reason === 'wrong' ? 'error' : 'muted'}`;
  why.textContent = reason === 'wrong'
    ? `The server refused this token (401${problem?.detail ? `: ${problem.detail}` : ''}). Check it and try again.`
    : reason === 'missing'
      ? 'This server was started with --token: every API request needs the token. Examples, jobs and renders load once it is given.'
      : 'The token sent with every API request of this tab.';
  dlg.dataset.reason = reason;
  input.value = reason === 'wrong' ? api.currentToken() : '';
  tokenAsk = new Promise((resolve) => {
    const done = (t) => {
      dlg.removeEventListener('close', onClose);
      $('token-cancel').removeEventListener('click', onCancel);
      tokenAsk = null;
      if (dlg.open) dlg.close();
      if (t || reason !== 'change') updateTokenState(t ? 'given' : 'refused');
      resolve(t);
    };
    const onClose = () => done(dlg.returnValue === 'ok' && input.value.trim() ? input.value.trim() : null);
    const onCancel = () => {
      dlg.returnValue = 'cancel';
      done(null);
    };
    dlg.returnValue = '';
    dlg.addEventListener('close', onClose);
    $('token-cancel').addEventListener('click', onCancel);
    dlg.showModal();
    input.focus();
    if (reason === 'wrong') input.select();
  });
  return tokenAsk;
}

/** The header's token button: shown once the server asked for a token. */
function updateTokenState(what) {
  const b = $('token-button');
  b.hidden = false;
  b.dataset.state = what;
  b.textContent = what === 'refused' ? 'API token needed' : 'API token';
  if (what === 'refused') {
    showSubmitMessage('No API token: this server answers 401 to every request, so examples, jobs and renders stay empty. Use the "API token needed" button above.');
  }
}

api.setTokenPrompt(askToken);

async function reloadLists() {
  const sel = $('examples');
  while (sel.options.length > 1) sel.remove(1);
  showSubmitMessage('');
  await Promise.all([loadExamples(), gallery.refresh().catch((e) => showLoadError('the jobs', e))]);
  showExampleInMenu();
}

async function start() {
  if (api.currentToken()) updateTokenState('given');
  updateLink();
  const draft = loadDraft();
  if (draft?.source) {
    state.exampleName = draft.name ?? null;
    if (['auto', 'text', 'json'].includes(draft.encoding)) $('encoding').value = draft.encoding;
    setEditor(draft.source, typeof draft.job === 'string' ? draft.job : null);
    state.editorEdited = draft.edited === true;
  }
  api.health().then((ok) => {
    $('server-state').textContent = ok ? 'server ok' : 'server unhealthy';
    $('server-state').dataset.ok = String(ok);
  }).catch(() => {
    $('server-state').textContent = 'server unreachable';
    $('server-state').dataset.ok = 'false';
  });
  await Promise.all([loadExamples(), gallery.refresh().catch((e) => showLoadError('the jobs', e))]);
  showExampleInMenu();
  // after a reload, show again the job this browser showed last (if the server still has it)
  let last = null;
  try { last = localStorage.getItem('rt.current'); } catch { /* ignore */ }
  const again = last && gallery.jobs.get(last);
  if (again) openJob(again);
  document.body.dataset.ready = 'true';
}

start();
