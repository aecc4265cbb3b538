// The Grade view grades two random homework-2 cases: our own render passes,
// the same render darkened by 5 % fails and is named the worst case; a row
// opens its reference, candidate, diff and FLIP map.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, screenshot, artifactsDir } from './harness.mjs';

const T = 'grade';

/** Scales every sample of a binary PPM (P6, maxval 255) by f. */
function darkenPpm(buf, f) {
  const bytes = new Uint8Array(buf);
  let fields = 0, pos = 0;
  while (fields < 4) {  // magic, width, height, maxval, each followed by one whitespace
    while (/\s/.test(String.fromCharCode(bytes[pos]))) ++pos;
    while (!/\s/.test(String.fromCharCode(bytes[pos]))) ++pos;
    ++fields;
  }
  ++pos;
  const out = Buffer.from(bytes);
  for (let i = pos; i < out.length; ++i) out[i] = Math.round(out[i] * f);
  return out;
}

const imgLoaded = (page, sel) => page.waitForFunction(
  (s) => { const i = document.querySelector(s); return i && i.complete && i.naturalWidth > 0; }, sel, { timeout: 20000 });

test('grade two random homework-2 cases', { timeout: 120000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    const dir = path.join(artifactsDir, 'grade-inputs');
    mkdirSync(dir, { recursive: true });
    const files = [];
    for (const [i, seed] of [[0, 31], [1, 32]]) {
      const scene = await (await page.request.get(`${url}/v1/scenes/random?homework=2&seed=${seed}`)).text();
      const ppm = await (await page.request.post(`${url}/v1/render?format=ppm`, {
        headers: { 'Content-Type': 'text/plain' }, data: scene })).body();
      const file = path.join(dir, `case${i}.ppm`);
      writeFileSync(file, i === 1 ? darkenPpm(ppm, 0.95) : ppm);
      files.push(file);
    }
    await page.selectOption('#grade-homework', '2');
    await page.fill('#grade-count', '2');
    await page.fill('#grade-seed', '31');
    await page.setInputFiles('#grade-images', files);
    await page.click('#grade-run');
    await page.waitForSelector('#grade-summary[data-state="succeeded"]', { timeout: 60000 });
    assert.equal(await page.getAttribute('#grade-table tr[data-case="0"]', 'data-passed'), 'true');
    assert.equal(await page.getAttribute('#grade-table tr[data-case="1"]', 'data-passed'), 'false');
    assert.equal(await page.getAttribute('#grade-summary', 'data-worst'), '1');
    assert.match(await page.textContent('#grade-summary'), /failed: 1 of 2 cases, score 0\.50, worst case 1/);
    assert.match(await page.textContent('#grade-table tr[data-case="1"]'), /differ by more than 8/);
    assert.match(await page.textContent('#grade-table tr[data-case="0"]'), /hw 2 seed 31/);

    await page.click('#grade-table tr[data-case="1"]');
    for (const id of ['#grade-ref', '#grade-cand', '#grade-diff', '#grade-flip']) await imgLoaded(page, id);
    const w = await page.evaluate(() => [document.querySelector('#grade-ref').naturalWidth,
      document.querySelector('#grade-cand').naturalWidth, document.querySelector('#grade-flip').naturalWidth]);
    assert.ok(w[0] > 0 && w[0] === w[1] && w[1] === w[2], `sizes ${w}`);
    await screenshot(page, T, 'two-cases', { fullPage: true });

    // a count that does not match the images is refused in the page
    await page.fill('#grade-count', '3');
    await page.click('#grade-run');
    await page.waitForSelector('#grade-message:not([hidden])');
    assert.match(await page.textContent('#grade-message'), /3 cases but 2 candidate images/);
  });
});
