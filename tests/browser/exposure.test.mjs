// The exposure slider on a large render (2400x1800, 51.8 MB of image.f32):
// the image shows from the PNG alone, the float data is fetched only when
// the slider is first touched, the first step answers from the PNG on the
// GPU (tone map undone) and the exact frame from the floats follows; the
// first response, the exact one and every step after them are timed. The figures go to stdout (and docs/PERFORMANCE.md by hand).
// The timing bounds are loose (a busy 2-core machine, software WebGL): they
// catch the old behaviour (seconds), not small regressions.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, waitForState, screenshot, examplesDir, visibleMean } from './harness.mjs';

const T = 'exposure';
const W = 2400, H = 1800;

/** hw2_sample at 2400x1800: a Whitted scene, a few seconds on two threads. */
function largeScene() {
  const src = readFileSync(path.join(examplesDir, 'hw2_sample.txt'), 'utf8');
  return src.replace(/^DIMENSIONS .*$/m, `DIMENSIONS ${W} ${H}`);
}

const visibleSum = (page) => visibleMean(page, 101);

test('exposure on a 2400x1800 render: floats fetched on first touch, steps timed', { timeout: 170000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    // count the bytes of image.f32 the page fetches
    await page.evaluate(() => {
      window.__f32 = 0;
      new PerformanceObserver((l) => {
        for (const e of l.getEntries()) if (/image\.f32/.test(e.name)) window.__f32 += 1;
      }).observe({ type: 'resource', buffered: true });
    });
    await page.fill('#source', largeScene());
    await page.click('#render');
    await waitForState(page, 'succeeded', 120000);
    const tDone = await page.evaluate(() => performance.now());
    // the slider is usable as soon as it is enabled: move it at once
    await page.waitForSelector('#exposure:not([disabled])', { timeout: 60000 });
    const tEnabled = await page.evaluate(() => performance.now());
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 60000 });
    const before = await visibleSum(page);
    const fetchedBeforeTouch = await page.evaluate(() => window.__f32);
    const t0 = await page.evaluate(() => performance.now());
    await page.locator('#exposure').fill('1');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1"]', { state: 'attached', timeout: 60000 });
    const t1 = await page.evaluate(() => performance.now());
    const firstExact = await page.getAttribute('#canvas', 'data-exact');
    // (the frontend before issue 17.7 had only exact frames, and no data-exact)
    if (!process.env.RT_EXPOSURE_BASELINE) await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1"][data-exact="true"]', { state: 'attached', timeout: 60000 });
    const t2 = await page.evaluate(() => performance.now());
    const brighter = await visibleSum(page);
    assert.ok(brighter > before * 1.1, `+1 EV: ${before} -> ${brighter}`);
    await screenshot(page, T, 'plus-1');

    // ten steps: the time from the input event to the frame that shows it
    const steps = [];
    for (let k = 0; k < 10; ++k) {
      const ev = (k % 2 ? 1 : -1) * (0.5 + 0.1 * k);
      const s = await page.evaluate(async (v) => {
        const slider = document.querySelector('#exposure');
        const c = document.querySelector('#canvas');
        const start = performance.now();
        slider.value = String(v);
        slider.dispatchEvent(new Event('input', { bubbles: true }));
        await new Promise((resolve) => {
          const done = () => c.dataset.ready === 'true' && c.dataset.exposure === slider.value;
          if (done()) return resolve();
          const mo = new MutationObserver(() => { if (done()) { mo.disconnect(); resolve(); } });
          mo.observe(c, { attributes: true });
        });
        // and until the browser painted it (the frame after the next one has begun)
        await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r())));
        return performance.now() - start;
      }, Number(ev.toFixed(1)));
      steps.push(s);
    }
    steps.sort((a, b) => a - b);
    const median = (steps[4] + steps[5]) / 2;
    // back at 0 EV the image is the server's PNG again
    await page.click('#exposure-reset');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="0"]', { state: 'attached', timeout: 30000 });
    assert.equal(await visibleSum(page), before);

    const phases = await page.evaluate(() => Object.fromEntries(
      ['rt-floats-asked', 'rt-floats-fetched', 'rt-floats-uploaded', 'rt-first-draw', 'rt-exact-draw']
        .map((n) => [n, performance.getEntriesByName(n)[0]?.startTime]).filter(([, t]) => t != null)));
    const figures = {
      slider_enabled_after_done_ms: Math.round(tEnabled - tDone),
      first_response_ms: Math.round(t1 - t0),
      first_response_exact: firstExact === 'true',
      exact_response_ms: Math.round(t2 - t0),
      first_response_after_done_ms: Math.round(t1 - tDone),
      step_median_ms: Math.round(median),
      step_max_ms: Math.round(steps.at(-1)),
      f32_fetches_before_touch: fetchedBeforeTouch,
    };
    console.log(`exposure figures (${W}x${H}): ${JSON.stringify(figures)}`);
    if (phases['rt-floats-asked'] != null) {
      const t = (n) => Math.round(phases[n] - phases['rt-floats-asked']);
      console.log(`first response phases (ms after the touch): first frame drawn ${t('rt-first-draw')}, floats fetched ${t('rt-floats-fetched')}, uploaded ${t('rt-floats-uploaded')}, exact frame drawn ${t('rt-exact-draw')}`);
    }
    if (process.env.RT_EXPOSURE_BASELINE) return;  // measuring the old frontend: no bounds
    assert.equal(fetchedBeforeTouch, 0, 'image.f32 fetched before the slider was touched');
    assert.ok(figures.slider_enabled_after_done_ms < 5000, `slider enabled ${figures.slider_enabled_after_done_ms} ms after done`);
    assert.ok(figures.step_median_ms < 250, `median exposure step ${figures.step_median_ms} ms`);
    assert.ok(figures.first_response_ms < 1500, `first response ${figures.first_response_ms} ms`);
  });
});

// Without WebGL2 (a browser with WebGL off) the worker tone-maps every step.
test('exposure without WebGL: the worker tone-maps', { timeout: 90000 }, async () => {
  await withApp({ browserArgs: ['--disable-webgl', '--disable-3d-apis'] }, async ({ page, url }) => {
    await openApp(page, url);
    assert.equal(await page.evaluate(() => !!document.createElement('canvas').getContext('webgl2')), false, 'WebGL2 is off');
    await page.fill('#source', readFileSync(path.join(examplesDir, 'hw2_sample.txt'), 'utf8'));
    await page.click('#render');
    await waitForState(page, 'succeeded', 60000);
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 30000 });
    const before = await visibleSum(page);
    await page.locator('#exposure').fill('1');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1"][data-exact="true"]', { state: 'attached', timeout: 60000 });
    assert.equal(await page.getAttribute('#viewer', 'data-mode'), 'worker');
    assert.ok((await visibleSum(page)) > before * 1.1);
    await page.waitForSelector('#canvas[data-mismatches="0"]', { state: 'attached', timeout: 30000 });
    await page.click('#exposure-reset');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="0"]', { state: 'attached', timeout: 30000 });
    assert.equal(await visibleSum(page), before);
    await screenshot(page, T, 'worker-reset');
  });
});
