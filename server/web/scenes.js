// The server keeps jobs and results but not the scene a job was submitted
// with (a job has only the scene's key). To reopen a job's scene from the
// gallery, this browser keeps each submitted source in localStorage, keyed by
// the job id: "rt.scene.<id>" -> {source, encoding, name, saved}. Only the
// newest kMaxScenes are kept. Jobs submitted elsewhere (curl, another browser)
// have no stored source.

const kPrefix = 'rt.scene.';
const kIndex = 'rt.scenes';  // job ids, oldest first
const kMaxScenes = 100;
const kDraft = 'rt.draft';

function read(key) {
  try {
    const v = localStorage.getItem(key);
    return v == null ? null : JSON.parse(v);
  } catch {
    return null;
  }
}

function write(key, value) {
  try {
    localStorage.setItem(key, JSON.stringify(value));
    return true;
  } catch {
    return false;  // storage full or disabled: the app works without it
  }
}

export function saveScene(jobId, { source, encoding, name }) {
  const index = (read(kIndex) ?? []).filter((id) => id !== jobId);
  index.push(jobId);
  while (index.length > kMaxScenes) {
    const old = index.shift();
    try { localStorage.removeItem(kPrefix + old); } catch { /* ignore */ }
  }
  let ok = write(kPrefix + jobId, { source, encoding, name: name ?? null, saved: Date.now() });
  while (!ok && index.length > 1) {
    // out of space: drop the oldest sources until this one fits
    const old = index.shift();
    try { localStorage.removeItem(kPrefix + old); } catch { /* ignore */ }
    ok = write(kPrefix + jobId, { source, encoding, name: name ?? null, saved: Date.now() });
  }
  write(kIndex, index);
}

/** {source, encoding, name} submitted from this browser as job jobId, or null. */
export function loadScene(jobId) {
  return read(kPrefix + jobId);
}

export function saveDraft(draft) {
  write(kDraft, draft);
}

export function loadDraft() {
  return read(kDraft);
}
