// Cancel a running render. The server holds every render once it is 2 %
// done (rt-server --hold-renders-while FILE, the file saying 0.02) until it
// is cancelled: the render runs, shows progress and can be cancelled on any
// machine, however fast, rather than on one where a big scene is slow.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { withApp, openApp, pickExample, waitForState, screenshot } from './harness.mjs';

const T = 'cancel';

test('cancel a running render; a queued job; a full queue', { timeout: 100000 }, async () => {
  const dir = mkdtempSync(path.join(tmpdir(), 'rt-hold-'));
  const hold = path.join(dir, 'hold');
  writeFileSync(hold, '0.02\n');
  try {
    await cancelFlow(hold);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});

async function cancelFlow(hold) {
  await withApp({ serverArgs: ['--render-threads', '1', '--queue-capacity', '1', '--hold-renders-while', hold] }, async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await pickExample(page, 'practice2.txt');
    const big = await page.inputValue('#source');
    await page.fill('#source', big);
    await page.click('#render');

    await waitForState(page, 'running', 30000);
    // progress from the event stream moves while it runs, and the elapsed time ticks
    await page.waitForFunction(() => document.querySelector('#progress').value > 0.005, null, { timeout: 30000 });
    const e1 = await page.textContent('#elapsed');
    await screenshot(page, T, 'running');
    const p = await page.evaluate(() => document.querySelector('#progress').value);
    assert.ok(p > 0 && p < 1, `progress ${p}`);
    assert.match(await page.textContent('#progress-label'), /^\d+%$/);
    assert.match(await page.textContent('#viewer-empty'), /Rendering… \d+%/);
    await page.waitForFunction((e) => document.querySelector('#elapsed').textContent !== e, e1, { timeout: 5000 });
    assert.equal(await page.isEnabled('#cancel'), true);

    const jobId = (await page.textContent('#job-id')).trim();
    await page.click('#cancel');
    await waitForState(page, 'cancelled', 30000);
    assert.equal(await page.isDisabled('#cancel'), true);
    // said as the user did it, not as HTTP ("cancelled by a DELETE request")
    assert.equal(await page.textContent('#job-error'), 'Cancelled.');
    assert.match(await page.textContent('#viewer-empty'), /cancelled/);
    assert.equal(await page.locator('#downloads').isHidden(), true);
    const st = await (await page.request.get(`${url}/v1/jobs/${jobId}`)).json();
    assert.equal(st.state, 'cancelled');
    assert.ok(st.progress < 1);
    // the gallery shows it as cancelled
    await page.waitForSelector(`#gallery .card[data-id="${jobId}"][data-state="cancelled"]`);
    await screenshot(page, T, 'cancelled');

    // One render runs, one waits in the queue (capacity 1), the next is refused with 429.
    await page.click('#render');
    await waitForState(page, 'running', 30000);
    // the queued one waits behind the held one, so it cannot finish before it is cancelled
    await page.fill('#source', big.replace('RAY_DEPTH 8', 'RAY_DEPTH 7'));
    await page.click('#render');
    await waitForState(page, 'queued', 10000);
    assert.match(await page.textContent('#viewer-empty'), /Queued/);
    assert.equal(await page.isEnabled('#cancel'), true);
    const queuedId = (await page.textContent('#job-id')).trim();
    allowConsoleError(/status of 429/);
    await pickExample(page, 'hw2_sample.txt');
    await page.keyboard.press('Control+Enter');
    await page.waitForFunction(() => /queue is full: retry in \d+ s/.test(document.querySelector('#submit-message').textContent));
    // the queued job is still the one shown (the refusal was not about the scene); cancel it
    assert.equal((await page.textContent('#job-id')).trim(), queuedId);
    assert.equal(await page.getAttribute('#on-screen', 'data-job'), queuedId);
    assert.equal(await page.getAttribute('#on-screen', 'data-link'), 'other');
    await screenshot(page, T, 'queue-full');
    await page.click('#cancel');
    await waitForState(page, 'cancelled', 10000);
    const q = await (await page.request.get(`${url}/v1/jobs/${queuedId}`)).json();
    assert.equal(q.state, 'cancelled');
  });
}
