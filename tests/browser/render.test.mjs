// Load the page, pick the official practice2 example, render it, watch the
// progress reach 100 %, and check the image: 1920x1080, pixels equal to the
// PNG from the API, the exposure slider changes them (on the GPU, after
// fetching image.f32 on the first touch), downloads are there.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { withApp, openApp, pickExample, waitForState, screenshot, visibleMean, compareCanvasToImagePng } from './harness.mjs';

const T = 'render';

test('render practice2 from the example menu', { timeout: 110000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    await screenshot(page, T, 'loaded');
    assert.equal(await page.title(), 'rt · Whitted render server');

    await pickExample(page, 'practice2.txt');
    const source = await page.inputValue('#source');
    assert.match(source, /^DIMENSIONS 1920 1080/);
    assert.equal(await page.locator('#gutter .ln:not(.spare)').count(), source.split('\n').length);

    // Progress from the event stream: record every value the bar shows.
    await page.evaluate(() => {
      window.__progress = [];
      const bar = document.querySelector('#progress');
      new MutationObserver(() => window.__progress.push(bar.value)).observe(bar, { attributes: true });
      const label = document.querySelector('#progress-label');
      window.__labels = [];
      new MutationObserver(() => window.__labels.push(label.textContent)).observe(label, { childList: true, characterData: true, subtree: true });
    });
    // Ctrl+Enter in the editor renders.
    await page.focus('#source');
    await page.keyboard.press('Control+Enter');
    await page.waitForSelector('#job-state[data-state="running"], #job-state[data-state="succeeded"]');
    await screenshot(page, T, 'submitted');
    await waitForState(page, 'succeeded', 90000);
    assert.equal(await page.textContent('#progress-label'), '100%');
    assert.equal(await page.evaluate(() => document.querySelector('#progress').value), 1);
    const labels = await page.evaluate(() => window.__labels);
    assert.equal(labels.at(-1), '100%');
    assert.ok(labels.length >= 2, `progress labels seen: ${labels}`);

    // The image: its real size, equal to the PNG from the API, decoded the same way.
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 60000 });
    await screenshot(page, T, 'rendered');
    const jobId = await page.getAttribute('#canvas', 'data-job');
    assert.match(jobId, /^j/);
    const check = await compareCanvasToImagePng(page);
    assert.deepEqual({ w: check.width, h: check.height }, { w: 1920, h: 1080 });
    assert.deepEqual({ w: check.pngWidth, h: check.pngHeight }, { w: 1920, h: 1080 });
    assert.equal(check.differing, 0, 'canvas pixels differ from image.png');
    assert.match(await page.textContent('#image-size'), /^1920×1080/);
    assert.match(await page.textContent('#rays-per-s'), /\d/);
    assert.notEqual(await page.textContent('#elapsed'), '—');

    // 1:1 shows the real size; Fit fits into the window.
    await page.click('#actual');
    assert.equal(await page.evaluate(() => document.querySelector('#canvas').clientWidth), 1920);
    await page.click('#fit');
    const fitted = await page.evaluate(() => document.querySelector('#canvas').clientWidth);
    assert.ok(fitted < 1280 && fitted > 300, `fitted width ${fitted}`);

    // Pixel readout under the cursor: 8-bit, and linear once the float data is in.
    const box = await page.locator('#canvas').boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.25);
    assert.match(await page.textContent('#pixel'), /^\(\d+, \d+\) {2}8-bit \d+ \d+ \d+ {2}linear: touch the exposure slider/);
    // image.f32 is not fetched until the slider is touched
    const f32Fetched = () => page.evaluate(() => performance.getEntriesByType('resource').filter((e) => /image\.f32/.test(e.name)).length);
    assert.equal(await f32Fetched(), 0);

    // Exposure: the pixels change, and back at 0 EV they equal the PNG again.
    const sample = () => visibleMean(page, 97);
    const before = await sample();
    await page.locator('#exposure').fill('1.5');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1.5"]', { state: 'attached', timeout: 30000 });
    assert.equal(await page.textContent('#exposure-value'), '+1.5');
    const brighter = await sample();
    assert.ok(brighter > before * 1.1, `exposure +1.5: ${before} -> ${brighter}`);
    // The touch starts the fetch; its resource-timing entry appears when the
    // body has arrived, which may be after the PNG-based tone map is shown.
    await page.waitForFunction(() => performance.getEntriesByType('resource').some((e) => /image\.f32/.test(e.name)), null, { timeout: 30000 });
    assert.equal(await f32Fetched(), 1);
    assert.equal(await page.getAttribute('#viewer', 'data-mode'), 'gl');
    assert.equal(await page.getAttribute('#viewer', 'data-showing'), 'gl');
    // the browser's own float32 tone map of image.f32 at 0 EV reproduces the PNG exactly
    await page.waitForSelector('#canvas[data-mismatches]', { state: 'attached', timeout: 30000 });
    assert.equal(await page.getAttribute('#canvas', 'data-integrator'), 'whitted');
    assert.equal(await page.getAttribute('#canvas', 'data-mismatches'), '0');
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.25);
    assert.match(await page.textContent('#pixel'), /^\(\d+, \d+\) {2}8-bit \d+ \d+ \d+ {2}linear [\d.e+-]+ [\d.e+-]+ [\d.e+-]+$/);
    await screenshot(page, T, 'exposure-plus-1.5');
    // the GPU's frame at 1:1 against the float32 tone map of tonemap.js (the server's arithmetic):
    // within one 8-bit level in every channel (the GPU's pow() and rounding are not the CPU's)
    await page.click('#actual');
    const gpu = await page.evaluate(async (id) => {
      const { toneMap } = await import('/tonemap.js');
      const g = document.querySelector('#gl-canvas');
      const o = new OffscreenCanvas(g.width, g.height);
      o.getContext('2d').drawImage(g, 0, 0);
      const shown = o.getContext('2d').getImageData(0, 0, g.width, g.height).data;
      const f32 = new Float32Array(await (await fetch(`/v1/jobs/${id}/image.f32`)).arrayBuffer());
      const want = toneMap(f32, new Uint8ClampedArray(shown.length), 1.5, 'whitted');
      let over = 0, max = 0;
      for (let k = 0; k < want.length; k += 4) {
        for (let c = 0; c < 3; ++c) {
          const d = Math.abs(want[k + c] - shown[k + c]);
          if (d > max) max = d;
          if (d > 1) ++over;
        }
      }
      return { w: g.width, h: g.height, over, max };
    }, jobId);
    assert.deepEqual([gpu.w, gpu.h], [1920, 1080], 'the GPU frame is full size at 1:1');
    assert.equal(gpu.over, 0, `GPU exposure frame off by more than one level in ${gpu.over} channels (max ${gpu.max})`);
    await page.click('#fit');
    await page.click('#exposure-reset');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="0"]', { state: 'attached', timeout: 30000 });
    assert.equal(await sample(), before);

    // Downloads: PNG, PFM, float32 (and PPM) of this job, served by the server.
    for (const [f, type] of [['png', 'image/png'], ['pfm', 'image/x-portable-floatmap'], ['f32', 'application/octet-stream'], ['ppm', 'image/x-portable-pixmap']]) {
      const href = await page.getAttribute(`#dl-${f}`, 'href');
      assert.equal(href, `/v1/jobs/${jobId}/image.${f}`);
      assert.equal(await page.getAttribute(`#dl-${f}`, 'download'), `${jobId}.${f}`);
      const res = await page.request.get(url + href);
      assert.equal(res.status(), 200, f);
      assert.equal(res.headers()['content-type'], type);
    }
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#dl-pfm')]);
    assert.equal(download.suggestedFilename(), `${jobId}.pfm`);
    const pfm = await download.path();
    assert.ok(pfm);

    await screenshot(page, T, 'final');
  });
});
