// Compare a render with a reference image: the official practice2.png through
// the file input, another one dropped on the drop zone; the server's metrics
// and the side-by-side, wipe and diff views.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { copyFileSync, readFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, pickExample, waitForState, screenshot, dataDir, sourceDir } from './harness.mjs';

const T = 'compare';

const imgLoaded = (page, sel) => page.waitForFunction(
  (s) => { const i = document.querySelector(s); return i && i.complete && i.naturalWidth > 0; }, sel, { timeout: 20000 });

test('compare practice2 with the official reference', { timeout: 100000 }, async () => {
  await withApp({}, async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    assert.equal(await page.isDisabled('#reference-file'), true, 'no render to compare with yet');
    await pickExample(page, 'practice2.txt');
    await page.click('#render');
    await waitForState(page, 'succeeded', 90000);
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 60000 });
    const jobId = await page.getAttribute('#canvas', 'data-job');

    // through the file input (the drop zone's "click to choose")
    await page.setInputFiles('#reference-file', path.join(dataDir, 'course/practice2.png'));
    await page.waitForSelector(`#compare-result[data-job="${jobId}"]:not([hidden])`);
    const metric = (id) => page.textContent(`#m-${id}`);
    // the same comparison from the API
    const ref = readFileSync(path.join(dataDir, 'course/practice2.png'));
    const api = await (await page.request.post(`${url}/v1/jobs/${jobId}/compare?threshold=8`, {
      headers: { 'Content-Type': 'image/png' }, data: ref })).json();
    assert.equal(await metric('mean'), api.mean_abs_diff.toFixed(4));
    assert.equal(await metric('max'), String(api.max_abs_diff));
    assert.equal(await metric('rmse'), api.rmse.toFixed(4));
    assert.equal(await metric('psnr'), `${api.psnr_db.toFixed(2)} dB`);
    assert.match(await metric('exact'), /^99\.\d+ %$/);
    assert.equal(await metric('thr'), '> 8');
    assert.match(await metric('over'), new RegExp(`^${api.pixels_over.count} \\(`));
    assert.ok(api.exact_share > 0.999, `exact share ${api.exact_share}`);

    // side by side: render and reference, both 1920x1080
    await imgLoaded(page, '#cmp-render');
    await imgLoaded(page, '#cmp-ref');
    assert.equal(await page.evaluate(() => document.querySelector('#cmp-ref').naturalWidth), 1920);
    assert.equal(await page.evaluate(() => document.querySelector('#cmp-render').naturalHeight), 1080);
    // the pixel readout under the cursor, for the picture
    const box = await page.locator('#canvas').boundingBox();
    await page.mouse.move(box.x + box.width * 0.62, box.y + box.height * 0.55);
    assert.match(await page.textContent('#pixel'), /8-bit \d+ \d+ \d+ {2}linear/);
    const shot = await screenshot(page, T, 'metrics-side-by-side', { fullPage: true });
    if (process.env.RT_UPDATE_DOCS_SCREENSHOT) {
      // RT_UPDATE_DOCS_SCREENSHOT=1 refreshes the README's picture of the frontend
      copyFileSync(shot, path.join(sourceDir, 'docs/frontend.png'));
    }

    // wipe
    await page.click('#compare-result [data-view="wipe"]');
    assert.equal(await page.isVisible('#cmp-wipe'), true);
    assert.equal(await page.isHidden('#cmp-side'), true);
    await page.locator('#wipe').fill('25');
    assert.equal(await page.evaluate(() => document.querySelector('#wipe-ref').style.clipPath), 'inset(0px 0px 0px 25%)');
    await imgLoaded(page, '#wipe-ref');
    await page.locator('#cmp-wipe').scrollIntoViewIfNeeded();
    await screenshot(page, T, 'wipe');

    // the server's diff image; enlarged marks make a few differing pixels visible when fitted
    await page.click('#compare-result [data-view="diff"]');
    await page.waitForSelector('#diff-canvas[data-ready="true"]');
    assert.match(await page.getAttribute('#diff-link', 'href'), new RegExp(`^/v1/jobs/${jobId}/diff\\.png\\?n=\\d+$`));
    const marked = () => page.evaluate(() => {
      const c = document.querySelector('#diff-canvas');
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let n = 0;
      for (let k = 0; k < d.length; k += 4) if (d[k] || d[k + 1] || d[k + 2]) ++n;
      return { n, w: c.width, h: c.height };
    });
    const enlarged = await marked();
    assert.deepEqual([enlarged.w, enlarged.h], [1920, 1080]);
    await page.locator('#cmp-diff').scrollIntoViewIfNeeded();
    await screenshot(page, T, 'diff');
    await page.uncheck('#diff-enlarge');
    const raw = await marked();
    // unenlarged, the server's own diff.png: at least the pixels it counted as not equal (it
    // also marks a square around each, so that isolated ones show at 1080p); enlarged, more
    const differing = Math.round((1 - api.exact_share) * 1920 * 1080);
    assert.ok(differing > 0);
    assert.ok(raw.n >= differing, `diff.png marks ${raw.n} pixels, ${differing} differ`);
    assert.ok(enlarged.n > raw.n, `enlarged ${enlarged.n} vs raw ${raw.n}`);

    // a new threshold compares again
    await page.fill('#threshold', '0');
    await page.dispatchEvent('#threshold', 'change');
    await page.waitForFunction(() => document.querySelector('#m-thr').textContent === '> 0');

    // dropping an image of another size on the drop zone: the server's 422, shown as such
    allowConsoleError(/status of 422/);
    const png = readFileSync(path.join(dataDir, 'course/practice1.png')).toString('base64');
    const dt = await page.evaluateHandle((b64) => {
      const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
      const d = new DataTransfer();
      d.items.add(new File([bytes], 'practice1.png', { type: 'image/png' }));
      return d;
    }, png);
    await page.dispatchEvent('#dropzone', 'dragover', { dataTransfer: dt });
    await page.dispatchEvent('#dropzone', 'drop', { dataTransfer: dt });
    await page.waitForFunction(() => /sizes differ/.test(document.querySelector('#compare-message').textContent));
    assert.match(await page.textContent('#compare-message'), /reference 640×480, render 1920×1080/);
    assert.equal(await page.isHidden('#compare-result'), true);
    await screenshot(page, T, 'size-mismatch');
  });
});
