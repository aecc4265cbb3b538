// The exposure slider's behaviour (the timings are exposure.bench.mjs's, a
// benchmark: no wall-clock bound here): the image shows from the PNG alone,
// the float data is fetched only when the slider is first touched, and then
// once; +1 EV brightens, the exact frame from the floats follows the first
// one, every step's frame shows its value, and 0 EV is the server's PNG again.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, waitForState, screenshot, examplesDir, visibleMean } from './harness.mjs';
import { runExposure } from './exposure_flow.mjs';

const T = 'exposure';
const visibleSum = (page) => visibleMean(page, 101);

test('exposure: floats fetched on first touch, exact frame follows, every step shown', { timeout: 170000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    const r = await runExposure(page, {
      width: 1200, height: 900, steps: 4, onPlusOne: () => screenshot(page, T, 'plus-1'),
    });
    console.log(`exposure figures (1200x900, not asserted): ${JSON.stringify(r.figures)}`);
    assert.equal(r.fetchedBeforeTouch, 0, 'image.f32 fetched before the slider was touched');
    assert.equal(r.fetchedAfterTouch, 1, 'image.f32 fetched once on the first touch');
    assert.ok(r.brighter > r.before * 1.1, `+1 EV: ${r.before} -> ${r.brighter}`);
    assert.equal(r.steps, 4);
    assert.equal(r.reset, r.before, 'back at 0 EV the image is the PNG again');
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
