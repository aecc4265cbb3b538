// Thin wrappers over the HTTP API (docs/API.md). Every request goes
// to this page's own origin: the page loads nothing from anywhere else.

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
  const res = await fetch(url, init);
  if (!res.ok) throw await readProblem(res);
  return { body: await res.json(), res };
}

/**
 * POST /v1/jobs. encoding: 'text' | 'json'. Answers the 202 job status;
 * throws ProblemError (400/413 with `errors`, 429 with Retry-After, …).
 */
export async function submitJob(source, encoding, { strict = false, blackAtLimit = false } = {}) {
  const params = new URLSearchParams();
  if (strict) params.set('strict', 'true');
  if (blackAtLimit) params.set('depth_limit_color', 'black');
  const q = params.toString();
  const { body } = await json('/v1/jobs' + (q ? '?' + q : ''), {
    method: 'POST',
    headers: { 'Content-Type': encoding === 'json' ? 'application/json' : 'text/plain; charset=utf-8' },
    body: source,
  });
  return body;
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
  const res = await fetch(url);
  if (!res.ok) throw await readProblem(res);
  return res.text();
}

/** The job's linear radiance: {width, height, data: Float32Array (RGB, rows top to bottom)}. */
export async function getFloatImage(status) {
  const res = await fetch(status.links.f32);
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
  const res = await fetch(status.links.png);
  if (!res.ok) throw await readProblem(res);
  return decodeImage(await res.blob());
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
