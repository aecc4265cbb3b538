// Validation errors from the server appear at the line (text scene) or at the
// line of the JSON Pointer (JSON scene) before any render starts.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, guardedPage, openApp, pickExample, screenshot } from './harness.mjs';

// One server and one browser for this file; each test has its own page (a fresh context).
let server;
let browser;
before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});
after(async () => {
  if (browser) await browser.close().catch(() => {});
  if (server) await server.stop();
});

async function withPage(fn) {
  const g = await guardedPage(browser, server.url);
  try {
    await fn({ ...g, url: server.url });
    g.assertClean();
  } finally {
    await g.context.close();
  }
}

const T = 'validation';

async function replaceSource(page, text) {
  await page.fill('#source', text);
}

test('a NaN on line 5 is shown at line 5, and nothing renders', { timeout: 60000 }, async () => {
  await withPage(async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await pickExample(page, 'practice1.txt');
    const lines = (await page.inputValue('#source')).split('\n');
    assert.match(lines[4], /^CAMERA_POSITION /);
    lines[4] = 'CAMERA_POSITION 0 nan 0';
    lines.splice(8, 0, 'SHININESS 3');  // an unknown command: a warning, line 9
    await replaceSource(page, lines.join('\n'));

    allowConsoleError(/status of 400/);
    await page.click('#render');
    await page.waitForSelector('#gutter .ln.error');
    await screenshot(page, T, 'text-error-at-line-5');

    // line 5 is marked (the server may add "the scene has no CAMERA_POSITION" at the end, as that line did not count)
    const errorLines = await page.$$eval('#gutter .ln.error', (els) => els.map((e) => e.dataset.line));
    assert.ok(errorLines.includes('5'), `error lines ${errorLines}`);
    assert.match(await page.getAttribute('#gutter .ln[data-line="5"]', 'title'), /NaN/);
    assert.deepEqual(await page.$$eval('#gutter .ln.warning', (els) => els.map((e) => e.dataset.line)), ['9']);
    // the note is drawn on line 5 itself, right of its text
    const note = page.locator('#notes .note.error[data-line="5"]');
    assert.match(await note.textContent(), /CAMERA_POSITION.*NaN/);
    const noteBox = await note.boundingBox();
    const lineBox = await page.locator('#gutter .ln[data-line="5"]').boundingBox();
    assert.ok(Math.abs(noteBox.y + noteBox.height / 2 - (lineBox.y + lineBox.height / 2)) < 6, 'note beside line 5');
    // the problem list names the line; clicking it selects that line in the editor
    const item = page.locator('#problems li.error').first();
    assert.equal(await item.getAttribute('data-line'), '5');
    assert.match(await item.textContent(), /line 5.*NaN/);
    await item.locator('button').click();
    const selected = await page.evaluate(() => {
      const t = document.querySelector('#source');
      return t.value.slice(t.selectionStart, t.selectionEnd);
    });
    assert.equal(selected, 'CAMERA_POSITION 0 nan 0');
    assert.match(await page.textContent('#submit-message'), /nothing was rendered/);

    // no job was created, none is shown
    assert.equal(await page.getAttribute('#job-state', 'data-state'), 'none');
    const jobs = await (await page.request.get(url + '/v1/jobs')).json();
    assert.equal(jobs.jobs.length, 0);

    // fixing the line and rendering again clears the markers
    lines[4] = 'CAMERA_POSITION 0 1.5 0';
    await replaceSource(page, lines.join('\n'));
    await page.keyboard.press('Control+Enter');
    await page.waitForSelector('#job-state[data-state="succeeded"]', { timeout: 30000 });
    assert.equal(await page.locator('#gutter .ln.error').count(), 0);
    assert.deepEqual(await page.$$eval('#gutter .ln.warning', (els) => els.map((e) => e.dataset.line)), ['9']);
    await page.waitForSelector('#canvas[data-ready="true"]');
    // practice1 has none of RAY_DEPTH, AMBIENT_LIGHT, NEW_LIGHT: a flat scene, and the browser saw
    // that (its check runs once the exposure slider fetched the float data)
    await page.focus('#exposure');
    await page.waitForSelector('#canvas[data-mismatches]', { state: 'attached', timeout: 30000 });
    assert.equal(await page.getAttribute('#canvas', 'data-integrator'), 'flat');
    assert.equal(await page.getAttribute('#canvas', 'data-mismatches'), '0');
    await screenshot(page, T, 'text-fixed-rendered');
  });
});

test('JSON scene errors are shown at the line of their JSON Pointer', { timeout: 60000 }, async () => {
  await withPage(async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await pickExample(page, 'practice2.json');
    const text = await page.inputValue('#source');
    const bad = text.replace('"fov_x": 1.5708', '"fov_x": "wide"').replace('"radii": [1, 1, 1], "position": [2, 1, -2]', '"radii": [1, -1, 1], "position": [2, 1, -2]');
    assert.notEqual(bad, text);
    await replaceSource(page, bad);
    const lineOf = (needle) => bad.split('\n').findIndex((l) => l.includes(needle)) + 1;

    allowConsoleError(/status of 400/, 2);
    await page.click('#render');
    await page.waitForSelector('#gutter .ln.error');
    await screenshot(page, T, 'json-errors-at-pointers');
    const errorLines = await page.$$eval('#gutter .ln.error', (els) => els.map((e) => Number(e.dataset.line)));
    assert.deepEqual(errorLines.sort((a, b) => a - b), [lineOf('"wide"'), lineOf('[1, -1, 1]')].sort((a, b) => a - b));
    const items = await page.$$eval('#problems li.error', (els) => els.map((e) => ({ path: e.dataset.path, line: Number(e.dataset.line) })));
    assert.deepEqual(items.find((i) => i.path === '/camera/fov_x')?.line, lineOf('"wide"'));
    // /objects/0/radii or, more precisely, /objects/0/radii/1: the same line
    assert.deepEqual(items.find((i) => i.path?.startsWith('/objects/0/radii'))?.line, lineOf('[1, -1, 1]'));
    // a long line's note stays inside the editor, on its line, in the lane right of the text
    const wide = page.locator(`#notes .note[data-line="${lineOf('"wide"')}"]`);
    assert.match(await wide.textContent(), /must be a number/);
    const wideBox = await wide.boundingBox();
    const codeBox = await page.locator('#source').boundingBox();
    const editorBox = await page.locator('#editor').boundingBox();
    assert.ok(wideBox.x >= codeBox.x + codeBox.width - 1, 'note right of the text area, not over it');
    assert.ok(wideBox.x + wideBox.width <= editorBox.x + editorBox.width + 1, 'note inside the editor');
    const wideLine = await page.locator(`#gutter .ln[data-line="${lineOf('"wide"')}"]`).boundingBox();
    assert.ok(Math.abs(wideBox.y - wideLine.y) < 3, 'note on its line');

    // a syntax error: the server names a byte offset, the editor its line
    const broken = bad.replace('"ray_depth": 8,', '"ray_depth": 8,,');
    await replaceSource(page, broken);
    await page.keyboard.press('Control+Enter');
    const want = broken.split('\n').findIndex((l) => l.includes('8,,')) + 1;
    await page.waitForFunction((n) => document.querySelector(`#gutter .ln.error[data-line="${n}"]`), want);
    assert.match(await page.textContent('#problems li.error'), /invalid JSON/);
    assert.equal(await page.getAttribute('#job-state', 'data-state'), 'none');
  });
});

// Issue 17.9: the note of `DIMENSIONS 64 48 7` hid "48 7". Notes now sit in a
// lane right of the text area: no note may overlap the text of any line, in
// the default width and in a narrow window, scrolled sideways or not.
test('error notes never cover the text they describe', { timeout: 60000 }, async () => {
  await withPage(async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await pickExample(page, 'practice1.txt');
    const text = (await page.inputValue('#source')).replace('DIMENSIONS 640 480', 'DIMENSIONS 64 48 7')
      .replace('CAMERA_FOV_X 1.5708', 'CAMERA_FOV_X 1.5708 and a long tail of extra arguments that runs past the editor edge');
    await replaceSource(page, text);
    await page.check('#strict');
    allowConsoleError(/status of 400/);
    await page.click('#render');
    await page.waitForSelector('#notes .note.error[data-line="1"]');
    const fovLine = text.split('\n').findIndex((l) => l.startsWith('CAMERA_FOV_X')) + 1;

    const overlaps = () => page.evaluate(() => {
      const ta = document.querySelector('#source');
      const r = ta.getBoundingClientRect();
      const cs = getComputedStyle(ta);
      // the text area's visible text region: notes must lie outside it, and inside the editor
      const textRight = r.left + ta.clientWidth;
      const ed = document.querySelector('#editor').getBoundingClientRect();
      const out = [];
      for (const n of document.querySelectorAll('#notes .note')) {
        const b = n.getBoundingClientRect();
        if (b.height === 0 || b.bottom < r.top || b.top > r.bottom) continue;  // scrolled out of view
        if (b.left < textRight - 0.5) out.push(`line ${n.dataset.line}: note at x=${b.left} over the text (text area ends at ${textRight})`);
        if (b.right > ed.right + 0.5) out.push(`line ${n.dataset.line}: note past the editor`);
      }
      return { out, padL: parseFloat(cs.paddingLeft), width: ta.clientWidth };
    });
    let o = await overlaps();
    assert.deepEqual(o.out, []);
    // "DIMENSIONS 64 48 7" itself is fully visible: the text area is wider than that line
    const ch = await page.evaluate(() => {
      const s = document.createElement('span');
      s.textContent = 'x'.repeat(100);
      s.style.font = getComputedStyle(document.querySelector('#source')).font;
      s.style.visibility = 'hidden';
      document.body.appendChild(s);
      const w = s.getBoundingClientRect().width / 100;
      s.remove();
      return w;
    });
    assert.ok(o.padL + 'DIMENSIONS 64 48 7'.length * ch < o.width, 'the first line fits beside the notes');
    // the notes stay level with their lines
    for (const line of [1, fovLine]) {
      const nb = await page.locator(`#notes .note[data-line="${line}"]`).boundingBox();
      const lb = await page.locator(`#gutter .ln[data-line="${line}"]`).boundingBox();
      assert.ok(Math.abs(nb.y - lb.y) < 3, `note of line ${line} level with it`);
    }
    await screenshot(page, T, 'notes-beside-the-text');

    // scrolled sideways to the end of the long line, and in a narrow window: still no overlap
    await page.evaluate(() => { const t = document.querySelector('#source'); t.scrollLeft = t.scrollWidth; t.dispatchEvent(new Event('scroll')); });
    o = await overlaps();
    assert.deepEqual(o.out, []);
    await page.setViewportSize({ width: 420, height: 860 });
    o = await overlaps();
    assert.deepEqual(o.out, []);
    await screenshot(page, T, 'notes-narrow');
  });
});

test('a typo of a required command is the error at its own line, a missing one marks no line', { timeout: 60000 }, async () => {
  await withPage(async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await pickExample(page, 'practice1.txt');
    const lines = (await page.inputValue('#source')).split('\n');
    const cam = lines.findIndex((l) => l.startsWith('CAMERA_POSITION '));
    const dims = lines.findIndex((l) => l.startsWith('DIMENSIONS '));
    assert.ok(cam >= 0 && dims >= 0);
    lines[cam] = lines[cam].replace('CAMERA_POSITION', 'CAMERA_POSITON');
    lines[dims] = '';  // DIMENSIONS gone: a scene-wide error, no line to blame
    await replaceSource(page, lines.join('\n'));

    allowConsoleError(/status of 400/);
    await page.click('#render');
    await page.waitForSelector('#problems li.error');
    await screenshot(page, T, 'typo-and-missing');
    // only the typo's line is marked red, and its note suggests the command
    const errorLines = await page.$$eval('#gutter .ln.error', (els) => els.map((e) => Number(e.dataset.line)));
    assert.deepEqual(errorLines, [cam + 1]);
    assert.match(await page.locator(`#notes .note.error[data-line="${cam + 1}"]`).textContent(), /did you mean CAMERA_POSITION/);
    // the problem list: the typo first, then the scene-wide error without a line
    const items = await page.$$eval('#problems li.error', (els) => els.map((e) => e.textContent));
    assert.match(items[0], new RegExp(`line ${cam + 1}.*CAMERA_POSITION`));
    assert.ok(items.some((t) => /^scene\b.*DIMENSIONS/.test(t.trim())), `items ${JSON.stringify(items)}`);
  });
});
