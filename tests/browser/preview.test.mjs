// Progressive display (issue 12.4): a long render shows its image before it
// ends, from the event stream's `preview` events (preview.png), and refines;
// at most one preview fetch is in flight; the job bar shows the elapsed
// time, the samples so far and an estimate of the time left; the samples
// field is sent as ?samples=. At the end the canvas is the final image.png.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, pickExample, waitForState, screenshot, examplesDir, compareCanvasToImagePng } from './harness.mjs';

const T = 'preview';

test('a long render shows previews that refine before done', { timeout: 170000 }, async () => {
  await withApp({ serverArgs: ['--render-threads', '1'] }, async ({ page, url }) => {
    // Every job's status links its preview (docs/API.md): a server without it is a
    // regression, and fails here rather than in the page below.
    const probe = await fetch(url + '/v1/jobs', { method: 'POST', headers: { 'Content-Type': 'text/plain' },
      body: readFileSync(path.join(examplesDir, 'practice1.txt'), 'utf8').replace('DIMENSIONS 640 480', 'DIMENSIONS 8 8') });
    assert.equal(probe.status, 202, 'the probe job is accepted');
    const status = await probe.json();
    assert.match(String(status.links?.preview), new RegExp(`^/v1/jobs/${status.id}/preview\\.png$`),
      `a job status links its preview: ${JSON.stringify(status.links)}`);
    // count preview.png fetches in flight (the page's own fetch, wrapped before it loads)
    await page.addInitScript(() => {
      window.__previewFetch = { now: 0, max: 0, total: 0 };
      const orig = window.fetch;
      window.fetch = async (...args) => {
        const u = String(args[0]?.url ?? args[0]);
        if (!/preview\.png/.test(u)) return orig(...args);
        const c = window.__previewFetch;
        c.total += 1;
        c.max = Math.max(c.max, ++c.now);
        try {
          const res = await orig(...args);
          await res.clone().arrayBuffer();  // in flight until the body is in
          return res;
        } finally {
          c.now -= 1;
        }
      };
    });
    const posted = [];
    page.on('request', (r) => { if (r.method() === 'POST' && /\/v1\/jobs/.test(r.url())) posted.push(r.url()); });
    await openApp(page, url);
    await pickExample(page, 'practice2.txt');
    // 16 samples of 1600x1200 on one thread, about 3 s on an idle machine: passes of 1, 4
    // and 16 samples (and previews of the tiles done so far in between, at most every 500 ms)
    const src = (await page.inputValue('#source')).replace('DIMENSIONS 1920 1080', 'DIMENSIONS 1600 1200');
    await page.fill('#source', src);
    await page.fill('#samples', '16');
    // every preview shown: its pass and a mean of a sparse pixel sample, and the job bar then
    await page.evaluate(() => {
      window.__previews = [];
      window.__bar = [];
      const c = document.querySelector('#canvas');
      new MutationObserver(() => {
        if (!c.dataset.preview || !c.width) return;
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let sum = 0, n = 0;
        for (let k = 0; k < d.length; k += 4 * 89, ++n) sum += d[k] + 2 * d[k + 1] + 3 * d[k + 2] + 5 * d[k + 3];
        window.__previews.push({ pass: c.dataset.preview, mean: sum / n, state: document.querySelector('#job-state').dataset.state });
        window.__bar.push({ elapsed: document.querySelector('#elapsed').textContent, samples: document.querySelector('#samples-done').textContent,
          eta: document.querySelector('#eta').textContent });
      }).observe(c, { attributes: true, attributeFilter: ['data-preview', 'width'] });
      // the estimate of the time left, as it changes
      window.__etas = [];
      const eta = document.querySelector('#eta');
      new MutationObserver(() => window.__etas.push(eta.textContent)).observe(eta, { childList: true, characterData: true, subtree: true });
    });
    await page.click('#render');
    await waitForState(page, 'running', 60000);
    await page.waitForFunction(() => window.__previews.length >= 1 || document.querySelector('#job-state').dataset.state === 'succeeded',
      null, { timeout: 150000 });
    if (await page.evaluate(() => window.__previews.length)) await screenshot(page, T, 'first-preview');
    await waitForState(page, 'succeeded', 150000);
    const previews = await page.evaluate(() => window.__previews);
    const bar = await page.evaluate(() => window.__bar);
    const etas = await page.evaluate(() => window.__etas);
    const fetches = await page.evaluate(() => window.__previewFetch);
    console.log(`previews shown: ${previews.length}, preview fetches: ${fetches.total} (at most ${fetches.max} at once), etas: ${etas.slice(0, 6).join(' | ')}`);

    assert.match(posted[0], /[?&]samples=16(&|$)/, `POST ${posted[0]}`);
    const running = previews.filter((p) => p.state === 'running');
    const distinct = new Set(running.map((p) => p.mean.toFixed(3)));
    assert.ok(distinct.size >= 2, `different previews before done: ${distinct.size} (${JSON.stringify(previews)})`);
    assert.ok(fetches.max <= 1, `preview fetches in flight at once: ${fetches.max}`);
    assert.ok(bar.some((b) => /\d/.test(b.samples)), `samples so far shown: ${JSON.stringify(bar)}`);
    assert.ok(bar.some((b) => /\d/.test(b.elapsed)));
    assert.ok(etas.some((e) => /^≈ \d/.test(e)), `an estimate of the time left: ${etas}`);

    // the end: the final image, not a preview
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 60000 });
    assert.equal(await page.getAttribute('#canvas', 'data-preview'), null);
    assert.equal(await page.locator('#eta-stat').isHidden(), true);
    assert.equal((await compareCanvasToImagePng(page)).differing, 0, 'the final canvas is image.png');
    await screenshot(page, T, 'done');
  });
});
