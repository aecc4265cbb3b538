// glTF in the browser: a .glb dropped on the scene editor renders at the
// size of the glTF size fields; the glTF example (a .gltf with data: URIs)
// loads into the editor and renders; a broken .glb lists its problem.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { withApp, openApp, pickExample, waitForState, screenshot, sourceDir } from './harness.mjs';

const T = 'gltf';
// Written for this project (tests/fuzz/seeds/gltf/README.md): one triangle, a camera, lights.
const glbPath = path.join(sourceDir, 'tests/fuzz/seeds/gltf/triangle-lights-camera.glb');

/** Drops a file (bytes given as base64) on the editor panel, as a user's drag and drop does. */
async function dropFile(page, name, bytes) {
  await page.evaluate(({ name, b64 }) => {
    const bin = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const dt = new DataTransfer();
    dt.items.add(new File([bin], name, { type: 'application/octet-stream' }));
    const panel = document.querySelector('.editor-panel');
    panel.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
    panel.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, { name, b64: Buffer.from(bytes).toString('base64') });
}

test('drop a .glb and it renders at the glTF size', { timeout: 90000 }, async () => {
  await withApp({}, async ({ page, url, allowConsoleError }) => {
    await openApp(page, url);
    await page.fill('#gltf-width', '96');
    await page.fill('#gltf-height', '64');
    await dropFile(page, 'triangle.glb', readFileSync(glbPath));
    await waitForState(page, 'succeeded', 60000);
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 30000 });
    await screenshot(page, T, 'glb-rendered');
    const size = await page.evaluate(() => {
      const c = document.querySelector('#canvas');
      return { w: c.width, h: c.height };
    });
    assert.deepEqual(size, { w: 96, h: 64 });
    assert.match(await page.textContent('#submit-message'), /accepted: triangle\.glb/);

    // A truncated GLB: refused, its problem listed, nothing rendered.
    allowConsoleError(/400/);
    const bytes = readFileSync(glbPath);
    await dropFile(page, 'broken.glb', bytes.subarray(0, bytes.length - 20));
    await page.waitForSelector('#problems li.error');
    assert.match(await page.textContent('#problems li.error'), /GLB/);
    assert.match(await page.textContent('#submit-message'), /broken\.glb/);
  });
});

test('the glTF example loads into the editor and renders', { timeout: 90000 }, async () => {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    await pickExample(page, 'mesh-cube.gltf');
    assert.match(await page.inputValue('#source'), /"asset"/);
    await page.click('#render');
    await waitForState(page, 'succeeded', 60000);
    await page.waitForSelector('#canvas[data-ready="true"]', { timeout: 30000 });
    await screenshot(page, T, 'example-rendered');
    const size = await page.evaluate(() => [document.querySelector('#canvas').width, document.querySelector('#canvas').height]);
    assert.deepEqual(size, [640, 480]);  // the glTF size fields' defaults
  });
});
