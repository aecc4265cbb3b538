// The exposure slider's flow on one render, shared by the behaviour test
// (exposure.test.mjs: asserts what happens, never how long it takes) and the
// latency benchmark (exposure.bench.mjs: prints how long it takes, asserts
// nothing about time). The page must be open on the app (openApp).
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { waitForState, examplesDir, visibleMean } from './harness.mjs';

/** hw2_sample at width x height: a Whitted scene. */
export function exposureScene(width, height) {
  const src = readFileSync(path.join(examplesDir, 'hw2_sample.txt'), 'utf8');
  return src.replace(/^DIMENSIONS .*$/m, `DIMENSIONS ${width} ${height}`);
}

const visibleSum = (page) => visibleMean(page, 101);

/**
 * Renders hw2_sample at width x height, then moves the slider to +1 EV, takes
 * `steps` further steps and resets to 0 EV. Returns what a test asserts on
 * (sums of visible pixels, image.f32 fetches before the first touch, whether
 * each step's frame showed its value) and the timings a benchmark prints
 * (ms: performance.now() on the page).
 */
export async function runExposure(page, { width, height, steps = 10, onPlusOne = async () => {} }) {
  // count the fetches of image.f32 the page makes
  await page.evaluate(() => {
    window.__f32 = 0;
    new PerformanceObserver((l) => {
      for (const e of l.getEntries()) if (/image\.f32/.test(e.name)) window.__f32 += 1;
    }).observe({ type: 'resource', buffered: true });
  });
  await page.fill('#source', exposureScene(width, height));
  await page.click('#render');
  // Generous bounds against a hang only: a slow machine is not a failure.
  await waitForState(page, 'succeeded', 150000);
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
  const firstExact = (await page.getAttribute('#canvas', 'data-exact')) === 'true';
  await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1"][data-exact="true"]', { state: 'attached', timeout: 60000 });
  const t2 = await page.evaluate(() => performance.now());
  // the resource timeline (synchronous, unlike the observer) once the exact frame is drawn
  const fetchedAfterTouch = await page.evaluate(() =>
    performance.getEntriesByType('resource').filter((e) => /image\.f32/.test(e.name)).length);
  const brighter = await visibleSum(page);
  await onPlusOne();

  // steps: from the input event to the frame that shows it, painted
  const stepMs = [];
  for (let k = 0; k < steps; ++k) {
    const ev = Number(((k % 2 ? 1 : -1) * (0.5 + 0.1 * k)).toFixed(1));
    stepMs.push(await page.evaluate(async (v) => {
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
    }, ev));
  }
  stepMs.sort((a, b) => a - b);
  // back at 0 EV the image is the server's PNG again
  await page.click('#exposure-reset');
  await page.waitForSelector('#canvas[data-ready="true"][data-exposure="0"]', { state: 'attached', timeout: 30000 });
  const reset = await visibleSum(page);

  const phases = await page.evaluate(() => Object.fromEntries(
    ['rt-floats-asked', 'rt-floats-fetched', 'rt-floats-uploaded', 'rt-first-draw', 'rt-exact-draw']
      .map((n) => [n, performance.getEntriesByName(n)[0]?.startTime]).filter(([, t]) => t != null)));
  const mid = stepMs.length ? (stepMs[(stepMs.length - 1) >> 1] + stepMs[stepMs.length >> 1]) / 2 : NaN;
  return {
    before, brighter, reset, fetchedBeforeTouch, fetchedAfterTouch, steps: stepMs.length, phases,
    figures: {
      slider_enabled_after_done_ms: Math.round(tEnabled - tDone),
      first_response_ms: Math.round(t1 - t0),
      first_response_exact: firstExact,
      exact_response_ms: Math.round(t2 - t0),
      first_response_after_done_ms: Math.round(t1 - tDone),
      step_median_ms: Math.round(mid),
      step_max_ms: Math.round(stepMs.at(-1) ?? NaN),
      f32_fetches_before_touch: fetchedBeforeTouch,
    },
  };
}
