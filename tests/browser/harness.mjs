// Shared by the browser tests: a real rt-server on a loopback port, headless
// Debian chromium through playwright-core, and guards that fail a test on any
// console error, page error or request to another origin.
import { spawn } from 'node:child_process';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
export const sourceDir = path.resolve(here, '../..');
export const serverBin = process.env.RT_SERVER ?? path.join(sourceDir, 'build/bin/rt-server');
export const webDir = process.env.RT_WEB_DIR ?? path.join(sourceDir, 'server/web');
export const examplesDir = process.env.RT_EXAMPLES_DIR ?? path.join(sourceDir, 'server/examples');
export const artifactsDir = process.env.RT_ARTIFACTS ?? path.join(sourceDir, 'build/browser-artifacts');
export const dataDir = path.join(sourceDir, 'tests/data');

/** Starts rt-server on --port 0; resolves {url, proc, stop()} once it printed its address. */
export async function startServer(extraArgs = []) {
  const args = ['--port', '0', '--web-dir', webDir, '--examples-dir', examplesDir, ...extraArgs];
  const proc = spawn(serverBin, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => {
    stderr += d;
    if (stderr.length > 20000) stderr = stderr.slice(-10000);
  });
  const started = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`rt-server did not start in 15 s\n${stderr}`)), 15000);
    const rl = createInterface({ input: proc.stdout });
    rl.once('line', (line) => {
      clearTimeout(timer);
      const m = /listening on (http:\/\/[^\s]+)/.exec(line);
      if (m) resolve(m[1].replace(/\/$/, ''));
      else reject(new Error(`unexpected first line from rt-server: ${line}`));
    });
    proc.once('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`rt-server exited with ${code}\n${stderr}`));
    });
    proc.once('error', (e) => {
      clearTimeout(timer);
      reject(e);
    });
  });
  let url;
  try {
    url = await started;
  } catch (e) {
    proc.kill('SIGKILL');  // started but unusable: do not leave it behind
    throw e;
  }
  proc.stdout.resume();
  const stop = async () => {
    if (proc.exitCode !== null || proc.signalCode !== null) return;
    const exited = new Promise((r) => proc.once('exit', r));
    proc.kill('SIGTERM');
    const t = setTimeout(() => proc.kill('SIGKILL'), 5000);
    await exited;
    clearTimeout(t);
  };
  return { url, proc, stop, stderr: () => stderr };
}

export async function launchBrowser(extraArgs = []) {
  return chromium.launch({
    executablePath: process.env.RT_CHROMIUM ?? '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', ...extraArgs],
  });
}

/**
 * A page with guards. `problems` collects console errors, page errors and
 * requests that leave the server's origin; assertClean() fails on any of them.
 * allowConsole: [RegExp] for console errors the test provokes on purpose
 * (Chromium logs every 4xx fetch as "Failed to load resource").
 */
export async function guardedPage(browser, baseUrl, { viewport = { width: 1280, height: 800 } } = {}) {
  const context = await browser.newContext({ viewport, acceptDownloads: true });
  const page = await context.newPage();
  const origin = new URL(baseUrl).origin;
  const problems = [];
  const allowed = [];
  page.on('console', (msg) => {
    if (msg.type() !== 'error') return;
    const text = `${msg.text()} @ ${msg.location()?.url ?? ''}`;
    if (allowed.some((a) => a.re.test(text) && a.left-- > 0)) return;
    problems.push(`console error: ${text}`);
  });
  page.on('pageerror', (err) => problems.push(`page error: ${err.message}`));
  page.on('request', (req) => {
    const u = req.url();
    if (u.startsWith('blob:') || u.startsWith('data:')) return;
    if (new URL(u).origin !== origin) problems.push(`request off the server's origin: ${u}`);
  });
  page.on('requestfailed', (req) => {
    // an EventSource closed by the page, an image replaced while loading: aborted on purpose
    if (/ERR_ABORTED/.test(req.failure()?.errorText ?? '')) return;
    problems.push(`request failed: ${req.url()} ${req.failure()?.errorText}`);
  });
  return {
    page,
    context,
    problems,
    /** Lets `count` console errors matching re pass (an error the test provokes). */
    allowConsoleError(re, count = 1) {
      allowed.push({ re, left: count });
    },
    assertClean() {
      if (problems.length) throw new Error(`browser problems:\n  ${problems.join('\n  ')}`);
    },
  };
}

let shotCounter = 0;
/** A screenshot under RT_ARTIFACTS: <test>-<nn>-<step>.png. */
export async function screenshot(page, test, step, opts = {}) {
  mkdirSync(artifactsDir, { recursive: true });
  const file = path.join(artifactsDir, `${test}-${String(++shotCounter).padStart(2, '0')}-${step}.png`);
  await page.screenshot({ path: file, ...opts });
  return file;
}

/** Opens the app and waits until it listed the examples and the jobs. */
export async function openApp(page, url) {
  await page.goto(url + '/');
  await page.waitForSelector('body[data-ready="true"]');
}

/** Picks an example by file name from the menu and waits until the editor has it. */
export async function pickExample(page, name) {
  const value = await page.locator(`#examples option[data-name="${name}"]`).getAttribute('value');
  await page.selectOption('#examples', value);
  await page.waitForFunction((n) => document.querySelector('#submit-message')?.textContent.includes(n), name);
}

/** Waits until the job bar shows a state. */
export async function waitForState(page, stateName, timeout = 60000) {
  await page.waitForSelector(`#job-state[data-state="${stateName}"]`, { timeout });
}

/** Runs fn(ctx) with a fresh server, browser and guarded page; always cleans up. */
export async function withApp(options, fn) {
  const server = await startServer(options.serverArgs ?? []);
  let browser;
  try {
    browser = await launchBrowser(options.browserArgs ?? []);
    const g = await guardedPage(browser, server.url, options);
    await fn({ ...g, server, browser, url: server.url });
    g.assertClean();
  } finally {
    if (browser) await browser.close().catch(() => {});
    await server.stop();
  }
}

/**
 * Mean channel value of a sparse sample (every `stride`-th pixel) of the
 * image as shown: the WebGL exposure canvas when it is up, else the 2D one.
 * A mean, since the WebGL canvas is as large as shown, not as the image.
 */
export function visibleMean(page, stride = 97) {
  return page.evaluate((step) => {
    const gl = document.querySelector('#gl-canvas');
    const src = gl && !gl.hidden ? gl : document.querySelector('#canvas');
    const c = new OffscreenCanvas(src.width, src.height);
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let sum = 0, n = 0;
    for (let k = 0; k < d.length; k += 4 * step, ++n) sum += d[k] + d[k + 1] + d[k + 2];
    return sum / n;
  }, stride);
}

/**
 * The 2D canvas against the image.png of the job it shows (data-job), decoded
 * as the page decodes it (no colour conversion, no premultiplied alpha):
 * {width, height} of the canvas, {pngWidth, pngHeight} of the PNG and
 * `differing`, how many RGBA bytes of the PNG differ from the canvas's.
 */
export function compareCanvasToImagePng(page) {
  return page.evaluate(async () => {
    const canvas = document.querySelector('#canvas');
    const shown = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
    const res = await fetch(`/v1/jobs/${canvas.dataset.job}/image.png`);
    const bmp = await createImageBitmap(await res.blob(), { colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const ctx = c.getContext('2d');
    ctx.drawImage(bmp, 0, 0);
    const png = ctx.getImageData(0, 0, c.width, c.height).data;
    let differing = 0;
    for (let k = 0; k < png.length; ++k) if (png[k] !== shown[k]) ++differing;
    return { width: canvas.width, height: canvas.height, pngWidth: bmp.width, pngHeight: bmp.height, differing };
  });
}
