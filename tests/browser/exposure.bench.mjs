// The exposure slider's latency on a large render (2400x1800, 51.8 MB of
// image.f32): prints the figures, asserts nothing about time. Not part of
// ./test.sh (a timing is not a test on a shared machine); run it on a quiet
// machine after a build:
//   node tests/browser/exposure.bench.mjs [--runs N] [--size WxH]
// Each run starts its own rt-server (build/bin/rt-server) and browser.
import { withApp, openApp } from './harness.mjs';
import { runExposure } from './exposure_flow.mjs';

const arg = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const runs = Number(arg('--runs', '3'));
const [width, height] = arg('--size', '2400x1800').split('x').map(Number);

for (let run = 1; run <= runs; ++run) {
  await withApp({}, async ({ page, url }) => {
    await openApp(page, url);
    const r = await runExposure(page, { width, height, steps: 10 });
    console.log(`run ${run} (${width}x${height}): ${JSON.stringify(r.figures)}`);
    if (r.phases['rt-floats-asked'] != null) {
      const t = (n) => Math.round(r.phases[n] - r.phases['rt-floats-asked']);
      console.log(`  phases (ms after the touch): first frame drawn ${t('rt-first-draw')}, floats fetched ${t('rt-floats-fetched')}, uploaded ${t('rt-floats-uploaded')}, exact frame drawn ${t('rt-exact-draw')}`);
    }
  });
}
