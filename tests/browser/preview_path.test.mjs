// A path-traced render refines pass by pass in the browser (issue 13's "the
// browser shows a path-traced render refining pass by pass", with issue 12's
// previews): a scene typed into the editor with SAMPLES 64 (passes 1, 4, 16,
// 64) shows at least two different previews while it runs, and at the end
// the canvas is the final image.png.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { withApp, openApp, waitForState, screenshot, compareCanvasToImagePng } from './harness.mjs';

const T = 'preview_path';

// A diffuse floor and ball under an emitting box: SCENE.md §8 (SAMPLES and
// EMISSION, no lights: path-traced), ~5 s on one render thread (at 320x240 a quiet machine finished it before the browser had fetched two previews).
const SCENE = [
  'DIMENSIONS 480 360', 'SAMPLES 64', 'RAY_DEPTH 4', 'BG_COLOR 0.1 0.1 0.1',
  'CAMERA_POSITION 0 1 4', 'CAMERA_RIGHT 1 0 0', 'CAMERA_UP 0 1 0', 'CAMERA_FORWARD 0 0 -1', 'CAMERA_FOV_X 1.2',
  'NEW_PRIMITIVE', 'PLANE 0 1 0', 'COLOR 0.8 0.8 0.8',
  'NEW_PRIMITIVE', 'ELLIPSOID 0.5 0.5 0.5', 'POSITION 0 0.5 0', 'COLOR 0.9 0.3 0.3',
  'NEW_PRIMITIVE', 'BOX 0.6 0.05 0.6', 'POSITION 0 2.5 0', 'COLOR 0 0 0', 'EMISSION 4 4 4', '',
].join('\n');

test('a path-traced render refines pass by pass before done', { timeout: 170000 }, async () => {
  await withApp({ serverArgs: ['--render-threads', '1'] }, async ({ page, url }) => {
    await openApp(page, url);
    await page.fill('#source', SCENE);
    // every preview shown: its pass and a mean of a sparse pixel sample
    await page.evaluate(() => {
      window.__previews = [];
      const c = document.querySelector('#canvas');
      new MutationObserver(() => {
        if (!c.dataset.preview || !c.width) return;
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let sum = 0, n = 0;
        for (let k = 0; k < d.length; k += 4 * 13, ++n) sum += d[k] + 2 * d[k + 1] + 3 * d[k + 2];
        window.__previews.push({ pass: c.dataset.preview, mean: sum / n, state: document.querySelector('#job-state').dataset.state });
      }).observe(c, { attributes: true, attributeFilter: ['data-preview', 'width'] });
    });
    await page.click('#render');
    await waitForState(page, 'succeeded', 150000);
    const previews = await page.evaluate(() => window.__previews);
    console.log(`previews shown: ${JSON.stringify(previews)}`);
    const job = await page.getAttribute('#canvas', 'data-job');
    const status = await (await fetch(`${url}/v1/jobs/${job}`)).json();
    assert.equal(status.integrator, 'path', JSON.stringify(status));
    assert.equal(status.passes, 4);
    const running = previews.filter((p) => p.state === 'running');
    const distinct = new Set(running.map((p) => `${p.pass}:${p.mean.toFixed(3)}`));
    assert.ok(distinct.size >= 2, `different previews before done: ${distinct.size} (${JSON.stringify(previews)})`);

    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 60000 });
    assert.equal(await page.getAttribute('#canvas', 'data-preview'), null);
    assert.equal((await compareCanvasToImagePng(page)).differing, 0, 'the final canvas is image.png');
    await screenshot(page, T, 'done');
  });
});
