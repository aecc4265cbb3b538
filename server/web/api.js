// Thin wrappers over the HTTP contract (docs/API.md). Every request goes to
// this page's own origin: the page loads nothing from anywhere else.
//
// A server started with --token answers 401 to every /v1/ request without
// `Authorization: Bearer <token>`. Every request here goes through
// apiFetch(), which adds the token and, on a 401, asks the page for one
// (setTokenPrompt) and retries. The token is kept in sessionStorage: for this
// tab only, gone when it closes. Images, downloads and the event stream are
// fetched the same way (an <img src>, <a href> or EventSource cannot send
// the header).

const kTokenKey = 'rt.token';
let token = readToken();
let tokenPrompt = null;    // async (reason: 'missing'|'wrong', problem) => token string, or null to give up
let pendingPrompt = null;  // one prompt at a time, shared by the requests that got 401 meanwhile

function readToken() {
  try {
    return sessionStorage.getItem(kTokenKey) || '';
  } catch {
    return '';
  }
}

/** The token in use ('' when none). */
export function currentToken() {
  return token;
}

export function setToken(t) {
  token = t || '';
  try {
    if (token) sessionStorage.setItem(kTokenKey, token);
    else sessionStorage.removeItem(kTokenKey);
  } catch { /* storage off: the token lasts as long as the page */ }
}

/** fn(reason, problem) -> Promise<string|null>: asked for a token after a 401. */
export function setTokenPrompt(fn) {
  tokenPrompt = fn;
}

function withAuth(init = {}) {
  if (!token) return init;
  const headers = new Headers(init.headers ?? {});
  headers.set('Authorization', `Bearer ${token}`);
  return { ...init, headers };
}

/**
 * fetch() with the bearer token. On 401 asks for a token (once for all the
 * requests waiting) and retries with it; answers the 401 when the user gives up.
 */
export async function apiFetch(url, init = {}) {
  for (;;) {
    const sent = token;
    const res = await fetch(url, withAuth(init));
    if (res.status !== 401 || !tokenPrompt) return res;
    if (token && token !== sent) continue;  // another request got a new token meanwhile
    let problem = null;
    try { problem = await res.clone().json(); } catch { /* not JSON */ }
    if (!pendingPrompt) {
      pendingPrompt = Promise.resolve(tokenPrompt(sent ? 'wrong' : 'missing', problem)).finally(() => {
        pendingPrompt = null;
      });
    }
    const t = await pendingPrompt;
    if (!t) return res;
    if (t !== token) setToken(t);
  }
}

/** An error answer (application/problem+json, RFC 9457) as a thrown value. */
export class ProblemError extends Error {
  constructor(status, problem, headers) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
    this.headers = headers;
  }
}

async function readProblem(res) {
  let body = null;
  try {
    body = await res.json();
  } catch {
    body = null;
  }
  if (!body || typeof body !== 'object') body = { title: res.statusText, status: res.status, detail: `HTTP ${res.status}` };
  return new ProblemError(res.status, body, res.headers);
}

async function json(url, init) {
  const res = await apiFetch(url, init);
  if (!res.ok) throw await readProblem(res);
  return { body: await res.json(), res };
}

/**
 * POST /v1/jobs. encoding: 'text' | 'json'. Answers the 202 job status;
 * throws ProblemError (400/413 with `errors`, 429 with Retry-After, …).
 */
export async function submitJob(source, encoding, { strict = false, blackAtLimit = false, samples = null } = {}) {
  const params = new URLSearchParams();
  if (strict) params.set('strict', 'true');
  if (samples != null) params.set('samples', String(samples));
  if (blackAtLimit) params.set('depth_limit_color', 'black');
  const q = params.toString();
  const { body } = await json('/v1/jobs' + (q ? '?' + q : ''), {
    method: 'POST',
    headers: { 'Content-Type': encoding === 'json' ? 'application/json' : 'text/plain; charset=utf-8' },
    body: source,
  });
  return body;
}

/**
 * POST /v1/jobs with a glTF scene: a .glb file (Blob) or a .gltf whose buffers
 * are data: URIs (Blob or string). width and height are required (a glTF has
 * no image size of its own).
 */
export async function submitGltf(body, { binary, width, height, samples = null, blackAtLimit = false }) {
  const params = new URLSearchParams({ width: String(width), height: String(height) });
  if (samples != null) params.set('samples', String(samples));
  if (blackAtLimit) params.set('depth_limit_color', 'black');
  const { body: st } = await json('/v1/jobs?' + params.toString(), {
    method: 'POST',
    headers: { 'Content-Type': binary ? 'model/gltf-binary' : 'model/gltf+json' },
    body,
  });
  return st;
}

export async function getJob(id) {
  return (await json(`/v1/jobs/${encodeURIComponent(id)}`)).body;
}

export async function listJobs(limit = 30) {
  return (await json(`/v1/jobs?limit=${limit}`)).body.jobs;
}

export async function cancelJob(id) {
  return (await json(`/v1/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' })).body;
}

export async function listExamples() {
  return (await json('/v1/examples')).body.examples;
}

export async function getExample(url) {
  const res = await apiFetch(url);
  if (!res.ok) throw await readProblem(res);
  return res.text();
}

/** The job's linear radiance: {width, height, data: Float32Array (RGB, rows top to bottom)}. */
export async function getFloatImage(status) {
  const res = await apiFetch(status.links.f32);
  if (!res.ok) throw await readProblem(res);
  const width = Number(res.headers.get('X-Image-Width')) || status.width;
  const height = Number(res.headers.get('X-Image-Height')) || status.height;
  const buf = await res.arrayBuffer();
  if (buf.byteLength !== width * height * 12) throw new Error(`image.f32 has ${buf.byteLength} bytes, expected ${width * height * 12}`);
  // Float32Array reads the platform's byte order; the wire format is little-endian,
  // as is every platform a browser runs this on. Check anyway.
  if (new Uint8Array(new Uint16Array([1]).buffer)[0] !== 1) throw new Error('big-endian platform: image.f32 needs swapping');
  return { width, height, data: new Float32Array(buf) };
}

/** Decodes a PNG (or any image the browser reads) into RGBA bytes, no colour conversion. */
export async function decodeImage(blob) {
  const bmp = await createImageBitmap(blob, { colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
  const c = new OffscreenCanvas(bmp.width, bmp.height);
  const ctx = c.getContext('2d', { willReadFrequently: true });
  ctx.drawImage(bmp, 0, 0);
  bmp.close();
  return ctx.getImageData(0, 0, c.width, c.height);
}

export async function getPngPixels(status) {
  return decodeImage(await getBlob(status.links.png));
}

/** Any /v1/ resource as a Blob (with the token); throws ProblemError. */
export async function getBlob(url) {
  const res = await apiFetch(url);
  if (!res.ok) throw await readProblem(res);
  return res.blob();
}

let thumbRoute = true;  // until a server answers 404 for thumb.png (one older than the route)

/**
 * A gallery thumbnail: thumb.png (longest side <= 256 px) when the server has
 * the route, else the full image.png. Answers a Blob.
 */
export async function getThumbnail(status) {
  if (thumbRoute) {
    const res = await apiFetch(status.links.thumb ?? `${status.links.self}/thumb.png`);
    if (res.ok) return res.blob();
    if (res.status !== 404) throw await readProblem(res);
    // 404 from an older server (no such route) or for a job gone meanwhile: image.png tells which
    const png = await apiFetch(status.links.png);
    if (!png.ok) throw await readProblem(png);
    thumbRoute = false;
    return png.blob();
  }
  return getBlob(status.links.png);
}

/** POST /v1/jobs/{id}/compare with the reference file's bytes. */
export async function compareJob(status, file, threshold) {
  const type = file.type === 'image/png' || /\.png$/i.test(file.name) ? 'image/png'
    : 'image/x-portable-pixmap';
  const url = `${status.links.compare}?threshold=${encodeURIComponent(threshold)}`;
  return (await json(url, { method: 'POST', headers: { 'Content-Type': type }, body: file })).body;
}

/** Server liveness, for the header badge. */
export async function health() {
  const res = await fetch('/healthz');
  return res.ok;
}
