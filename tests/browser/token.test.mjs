// rt-server --token: the page asks for the token when the server answers
// 401, says plainly when it is wrong, keeps it for the tab (sessionStorage),
// and then everything works with it: examples, gallery thumbnails, a render
// followed by its event stream, the image, the exposure's float data and a
// download. (Issue 17.3: the page said "server ok" and stayed silently empty.)
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { withApp, pickExample, waitForState, screenshot } from './harness.mjs';

const T = 'token';
const TOKEN = 'tok-3f9c1e2a';

test('the page asks for the API token, says when it is wrong, and works with it', { timeout: 120000 }, async () => {
  await withApp({ serverArgs: ['--token', TOKEN] }, async ({ page, url, allowConsoleError }) => {
    // every 401 is logged by Chromium as "Failed to load resource": the first
    // requests (examples, jobs, openapi) and the ones with the wrong token
    allowConsoleError(/status of 401/, 12);
    await page.goto(url + '/');
    const dialog = page.locator('#token-dialog');
    await dialog.waitFor({ state: 'visible' });
    assert.equal(await dialog.getAttribute('data-reason'), 'missing');
    assert.match(await page.textContent('#token-reason'), /--token/);
    await screenshot(page, T, 'asked');
    // nothing is listed before the token is given
    assert.equal(await page.locator('#examples option[data-name]').count(), 0);

    // a wrong token: refused, said so, asked again
    await page.fill('#token-input', 'not-the-token');
    await page.click('#token-ok');
    await page.waitForSelector('#token-dialog[data-reason="wrong"]', { state: 'visible' });
    assert.match(await page.textContent('#token-reason'), /refused this token.*wrong/);
    await screenshot(page, T, 'wrong');

    // the right one: examples and gallery load
    await page.fill('#token-input', TOKEN);
    await page.click('#token-ok');
    await page.waitForSelector('body[data-ready="true"]');
    await dialog.waitFor({ state: 'hidden' });
    assert.ok(await page.locator('#examples option[data-name]').count() >= 4);
    assert.equal(await page.evaluate(() => sessionStorage.getItem('rt.token')), TOKEN);

    // a render: submit, event stream, image (all need the token)
    await pickExample(page, 'practice1.txt');
    await page.click('#render');
    await waitForState(page, 'succeeded', 30000);
    await page.waitForSelector('#canvas[data-ready="true"]');
    const jobId = await page.getAttribute('#canvas', 'data-job');
    assert.equal(await page.evaluate(() => [document.querySelector('#canvas').width, document.querySelector('#canvas').height].join('x')), '640x480');
    // the exposure slider's float data
    await page.locator('#exposure').fill('1');
    await page.waitForSelector('#canvas[data-ready="true"][data-exposure="1"]', { state: 'attached', timeout: 30000 });
    // the gallery's thumbnail
    await page.waitForSelector(`#gallery .card[data-id="${jobId}"] .thumb img`);
    await page.waitForFunction((id) => document.querySelector(`#gallery .card[data-id="${id}"] .thumb img`).naturalWidth > 0, jobId);
    // a download: fetched with the token, saved from a blob
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#dl-png')]);
    assert.equal(download.suggestedFilename(), `${jobId}.png`);
    const { readFileSync } = await import('node:fs');
    const bytes = readFileSync(await download.path());
    assert.deepEqual([...bytes.subarray(0, 4)], [0x89, 0x50, 0x4e, 0x47], 'a PNG');
    await screenshot(page, T, 'rendered');

    // a reload in the same tab: no question, the lists load
    await page.reload();
    await page.waitForSelector('body[data-ready="true"]');
    assert.equal(await dialog.isVisible(), false);
    assert.ok(await page.locator('#examples option[data-name]').count() >= 4);
    await page.waitForSelector(`#gallery .card[data-id="${jobId}"]`);

    // without the token the API really is closed (the page is not just decoration)
    const res = await page.request.get(url + '/v1/jobs');
    assert.equal(res.status(), 401);
  });
});

test('cancelling the token question says why the page is empty', { timeout: 60000 }, async () => {
  await withApp({ serverArgs: ['--token', TOKEN] }, async ({ page, url, allowConsoleError }) => {
    allowConsoleError(/status of 401/, 12);
    await page.goto(url + '/');
    await page.locator('#token-dialog').waitFor({ state: 'visible' });
    await page.click('#token-cancel');
    await page.waitForSelector('body[data-ready="true"]');
    assert.match(await page.textContent('#submit-message'), /No API token/);
    assert.equal(await page.getAttribute('#token-button', 'data-state'), 'refused');
    await screenshot(page, T, 'cancelled');
    // the header button asks again; with the token the lists load
    await page.click('#token-button');
    await page.fill('#token-input', TOKEN);
    await page.click('#token-ok');
    await page.waitForFunction(() => document.querySelectorAll('#examples option[data-name]').length >= 4);
    assert.equal(await page.getAttribute('#token-button', 'data-state'), 'given');
  });
});
