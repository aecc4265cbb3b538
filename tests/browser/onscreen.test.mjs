// Editor and image never disagree (issue 17.8), and the smaller things of
// 17.10: the page says which job is on screen and whether the editor holds
// its scene; a job submitted elsewhere (curl) opened from the gallery says
// its scene is not here; a refused submit clears the old image; the
// exposure of one job does not carry over to the next; the Example menu
// shows the loaded example, also after a reload.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { withApp, openApp, pickExample, waitForState, screenshot } from './harness.mjs';

const T = 'onscreen';

test('which job is on screen, and whose scene the editor holds', { timeout: 120000 }, async () => {
  await withApp({}, async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'none');

    // the Example menu keeps showing the example that was loaded
    await pickExample(page, 'practice1.txt');
    const practice1 = await page.inputValue('#source');
    const menuName = () => page.evaluate(() => document.querySelector('#examples').selectedOptions[0]?.dataset.name ?? '');
    assert.equal(await menuName(), 'practice1.txt');
    await page.click('#render');
    await waitForState(page, 'succeeded', 30000);
    await page.waitForSelector('#canvas[data-ready="true"]');
    const first = await page.getAttribute('#canvas', 'data-job');
    assert.equal(await page.getAttribute('#on-screen', 'data-job'), first);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'same');
    assert.match(await page.textContent('#on-screen'), new RegExp(`job ${first}, rendered from the scene in the editor`));
    assert.equal(await menuName(), 'practice1.txt');

    // editing says the editor changed since the image
    await page.focus('#source');
    await page.keyboard.press('Control+End');
    await page.keyboard.type('\n');
    await page.waitForSelector('#on-screen[data-link="edited"]');
    assert.match(await page.textContent('#editor-link'), /edited since/);

    // an exposure on this job...
    await page.locator('#exposure').fill('2');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="2"]', { state: 'attached', timeout: 30000 });
    assert.equal(await page.textContent('#exposure-value'), '+2.0');

    // ...does not carry over to the next job
    await pickExample(page, 'hw2_sample.txt');
    assert.equal(await menuName(), 'hw2_sample.txt');
    await page.click('#render');
    await page.waitForFunction((id) => {
      const c = document.querySelector('#canvas');
      return c.dataset.job && c.dataset.job !== id && c.dataset.ready === 'true';
    }, first, { timeout: 30000 });
    const second = await page.getAttribute('#canvas', 'data-job');
    assert.equal(await page.inputValue('#exposure'), '0');
    assert.equal(await page.textContent('#exposure-value'), '0.0');
    assert.equal(await page.getAttribute('#canvas', 'data-exposure'), '0');
    assert.equal(await page.getAttribute('#viewer', 'data-showing'), 'png');

    // a job submitted with curl, opened from the gallery: its image, and the editor says it is not its scene
    const res = await page.request.post(url + '/v1/jobs', { headers: { 'Content-Type': 'text/plain' }, data: practice1.replace('DIMENSIONS 640 480', 'DIMENSIONS 320 240') });
    assert.equal(res.status(), 202);
    const apiJob = (await res.json()).id;
    await page.click('#gallery-refresh');
    const card = page.locator(`#gallery .card[data-id="${apiJob}"]`);
    await card.waitFor();
    const editorBefore = await page.inputValue('#source');
    await card.locator('button').click();
    await page.waitForFunction((id) => document.querySelector('#canvas').dataset.job === id &&
      document.querySelector('#canvas').dataset.ready === 'true', apiJob, { timeout: 30000 });
    assert.equal(await page.getAttribute('#on-screen', 'data-job'), apiJob);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'other');
    assert.match(await page.textContent('#editor-link'), new RegExp(`not the scene of job ${apiJob} \\(it was not submitted from this browser`));
    assert.equal(await page.inputValue('#source'), editorBefore, 'the editor keeps the user\'s text');
    await screenshot(page, T, 'api-job-from-gallery');

    // reopening a job submitted here brings its scene back, and the menu its example
    await page.locator(`#gallery .card[data-id="${first}"] button`).click();
    await page.waitForFunction((id) => document.querySelector('#canvas').dataset.job === id &&
      document.querySelector('#canvas').dataset.ready === 'true', first, { timeout: 30000 });
    assert.equal(await page.inputValue('#source'), practice1);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'same');
    assert.equal(await menuName(), 'practice1.txt');

    // the menu remembers across a reload (the draft keeps the example's name)
    await page.reload();
    await page.waitForSelector('body[data-ready="true"]');
    assert.equal(await menuName(), 'practice1.txt');
    await page.waitForSelector('#canvas[data-ready="true"]');
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'same');

    // a refused submit: the old image goes, and the page says nothing is on screen
    allowConsoleError(/status of 400/);
    await page.fill('#source', practice1.replace('CAMERA_FOV_X 1.5708', 'CAMERA_FOV_X abc'));
    await page.click('#render');
    await page.waitForSelector('#gutter .ln.error');
    assert.equal(await page.getAttribute('#job-state', 'data-state'), 'none');
    assert.equal(await page.locator('#canvas').isHidden(), true);
    assert.match(await page.textContent('#viewer-empty'), /Nothing rendered/);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'none');
    assert.match(await page.textContent('#on-screen'), /Nothing on screen: the last submit was refused/);
    assert.equal(await page.locator('#downloads').isHidden(), true);
    assert.equal(await page.locator('#gallery .card.current').count(), 0);
    await screenshot(page, T, 'refused-submit');
    assert.ok(second);
  });
});
