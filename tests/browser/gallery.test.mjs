// The gallery lists the server's recent jobs after a reload, and a card
// reopens its job and (kept in this browser) its scene. The layout holds at
// 1280x800 and in a narrow window.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { withApp, openApp, pickExample, waitForState, screenshot } from './harness.mjs';

const T = 'gallery';

const noHorizontalOverflow = (page) => page.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth);

test('the gallery survives a reload and reopens a scene', { timeout: 90000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    await pickExample(page, 'practice1.txt');
    const practice1 = await page.inputValue('#source');
    await page.click('#render');
    await waitForState(page, 'succeeded', 30000);
    const first = (await page.textContent('#job-id')).trim();

    await pickExample(page, 'hw2_sample.txt');
    await page.keyboard.press('Control+Enter');
    await page.waitForFunction((id) => {
      const t = document.querySelector('#job-id').textContent.trim();
      return t && t !== id && document.querySelector('#job-state').dataset.state === 'succeeded';
    }, first, { timeout: 30000 });
    const second = (await page.textContent('#job-id')).trim();
    await page.waitForSelector('#canvas[data-ready="true"]');

    await page.reload();
    await page.waitForSelector('body[data-ready="true"]');
    // newest first, with thumbnails, states and timings
    const cards = await page.$$eval('#gallery .card', (els) => els.map((e) => ({ id: e.dataset.id, state: e.dataset.state })));
    assert.deepEqual(cards, [{ id: second, state: 'succeeded' }, { id: first, state: 'succeeded' }]);
    const card = page.locator(`#gallery .card[data-id="${first}"]`);
    await card.locator('img').scrollIntoViewIfNeeded();
    // thumb.png (longest side <= 256) when the server has it, else image.png (640 wide)
    const thumbRoute = (await page.request.get(`${url}/v1/jobs/${first}/thumb.png`)).status() === 200;
    await page.waitForFunction(({ id, thumbRoute }) => {
      const img = document.querySelector(`#gallery .card[data-id="${id}"] img`);
      if (!img || !img.complete || !img.naturalWidth) return false;
      return thumbRoute ? Math.max(img.naturalWidth, img.naturalHeight) <= 256 : img.naturalWidth === 640;
    }, { id: first, thumbRoute });
    const fetched = await page.evaluate(() => performance.getEntriesByType('resource').map((e) => new URL(e.name).pathname));
    assert.ok(fetched.includes(`/v1/jobs/${first}/${thumbRoute ? 'thumb' : 'image'}.png`), `thumbnail fetched: ${fetched.filter((u) => /jobs\//.test(u))}`);
    assert.match(await card.locator('.size').textContent(), /^640×480$/);
    assert.match(await card.locator('.time').textContent(), /\d+(\.\d+)? (ms|s)/);
    await screenshot(page, T, 'after-reload', { fullPage: true });

    // the draft survived too, and the job shown last is shown again
    assert.match(await page.inputValue('#source'), /^DIMENSIONS 664 510/);
    await page.waitForFunction((id) => document.querySelector('#canvas').dataset.job === id &&
      document.querySelector('#canvas').dataset.ready === 'true', second);
    assert.equal(await page.textContent('#job-state'), 'succeeded');
    // reopening the first job brings back its scene and its image
    await card.locator('button').click();
    await page.waitForFunction((id) => document.querySelector('#canvas').dataset.job === id &&
      document.querySelector('#canvas').dataset.ready === 'true', first);
    assert.equal(await page.inputValue('#source'), practice1);
    assert.equal(await page.getAttribute(`#gallery .card[data-id="${first}"]`, 'class'), 'card current');
    assert.equal(await page.textContent('#job-state'), 'succeeded');
    assert.equal(await page.evaluate(() => [document.querySelector('#canvas').width, document.querySelector('#canvas').height].join('x')), '640x480');
    assert.equal(await noHorizontalOverflow(page), true, 'no horizontal scrolling at 1280x800');
    await page.evaluate(() => window.scrollTo(0, 0));
    await screenshot(page, T, 'reopened-1280x800');

    // a narrow window: one column, nothing wider than the window
    await page.setViewportSize({ width: 420, height: 860 });
    assert.equal(await noHorizontalOverflow(page), true, 'no horizontal scrolling at 420 px');
    const editor = await page.locator('#editor').boundingBox();
    const viewer = await page.locator('#viewer').boundingBox();
    assert.ok(viewer.y > editor.y + editor.height, 'result below the editor');
    assert.ok(editor.width <= 420 && viewer.width <= 420);
    await screenshot(page, T, 'narrow-420', { fullPage: true });
  });
});
