// Tests a viewer.html in headless Debian Chromium (playwright-core, /usr/bin/chromium, WebGL
// through SwiftShader, no network): the page loads with no console or page error, the canvas is
// not blank, the play button and the time scrubber work, and at t = 0 and t = end the part
// nodes equal poses.source / poses.transformed of the report.json beside the viewer (skipped
// when the report has no poses); with a target model, its ghost's toggle shows and hides it.
// Hovering the model should show a part name (warning only).
// Usage: node test-viewer.mjs VIEWER.html [SCREENSHOT.png]
// Exit status: 0 pass, 1 failure, 2 unreadable input or no browser.
import { mkdtemp, readFile, rm } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const CHROMIUM = process.env.TRANSFORMABLE_CHROMIUM || '/usr/bin/chromium';
const ARGS = [
  '--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  '--no-first-run', '--disable-quic',
];
const TOLERANCE = 1e-4;
const BACKGROUND = [0xe9, 0xec, 0xf0]; // scene.background in viewer.js

const [viewerPath, screenshotPath] = process.argv.slice(2);
if (!viewerPath || process.argv.length > 4) {
  console.error('usage: node test-viewer.mjs VIEWER.html [SCREENSHOT.png]');
  process.exit(2);
}
if (!existsSync(viewerPath)) {
  console.error(`${viewerPath}: no such file`);
  process.exit(2);
}

// The poses to expect, from report.json beside the viewer.
let poses = null;
const reportPath = path.join(path.dirname(viewerPath), 'report.json');
try {
  const report = JSON.parse(await readFile(reportPath, 'utf8'));
  if (report.poses?.source && report.poses?.transformed) poses = report.poses;
  else console.log(`${viewerPath}: skipped the pose check: ${reportPath} has no poses yet`);
} catch (e) {
  console.log(`${viewerPath}: skipped the pose check: ${reportPath}: ${e.message}`);
}

const failures = [];
const fail = (message) => failures.push(message);

function comparePoses(label, actual, expected) {
  const diff = (a, b, s = 1) => Math.max(...a.map((v, i) => Math.abs(v - s * b[i])));
  for (const name of Object.keys(expected)) if (!(name in actual)) fail(`${label}: no node "${name}" in the viewer`);
  for (const [name, got] of Object.entries(actual)) {
    const want = expected[name];
    if (!want) { fail(`${label}: node "${name}" is not in the report`); continue; }
    const dt = diff(got.translation, want.translation);
    const dq = Math.min(diff(got.rotation, want.rotation), diff(got.rotation, want.rotation, -1));
    if (!(dt <= TOLERANCE && dq <= TOLERANCE))
      fail(`${label}: node "${name}": translation ${JSON.stringify(got.translation)} vs ${JSON.stringify(want.translation)}, ` +
           `rotation ${JSON.stringify(got.rotation)} vs ${JSON.stringify(want.rotation)}`);
  }
}

const userDataDir = await mkdtemp(path.join(os.tmpdir(), 'transformable-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM, headless: true, args: ARGS, viewport: { width: 1000, height: 700 }, timeout: 60000,
  });
} catch (e) {
  console.error(`cannot launch ${CHROMIUM}: ${e.message.split('\n')[0]}`);
  await rm(userDataDir, { recursive: true, force: true });
  process.exit(2);
}

try {
  const page = context.pages()[0] ?? await context.newPage();
  page.on('console', (msg) => {
    if (msg.type() === 'error') fail(`console error: ${msg.text()}`);
    if (msg.type() === 'warning') console.warn(`${viewerPath}: console warning: ${msg.text()}`);
  });
  page.on('pageerror', (error) => fail(`page error: ${error.message}`));
  // file:// only: any other request is a bug (the page must work with no network).
  await page.route(/^(?!file:|data:|blob:)/, (route) => { fail(`network request: ${route.request().url()}`); route.abort(); });

  await page.goto(pathToFileURL(path.resolve(viewerPath)).href);
  await page.waitForFunction(() => window.transformableViewer?.ready || window.transformableViewer?.errors.length > 0,
    null, { timeout: 30000 });
  const errors = await page.evaluate(() => window.transformableViewer.errors);
  if (errors.length > 0) throw new Error(`the viewer reports: ${errors.join('; ')}`);
  const duration = await page.evaluate(() => window.transformableViewer.duration);
  if (!(duration > 0)) fail(`duration is ${duration}`);

  // t = 0 through the API, t = end through the scrubber as a user drags it.
  await page.evaluate(() => window.transformableViewer.setTime(0));
  const atStart = await page.evaluate(() => window.transformableViewer.nodes());
  await page.evaluate(() => {
    const scrubber = document.getElementById('scrubber');
    scrubber.value = scrubber.max;
    scrubber.dispatchEvent(new Event('input', { bubbles: true }));
  });
  const atEnd = await page.evaluate(() => window.transformableViewer.nodes());
  const label = await page.locator('#time').textContent();
  if (!label.startsWith(`${duration.toFixed(2)} /`)) fail(`the time label says "${label}" at the end`);
  if (poses) {
    comparePoses('t=0', atStart, poses.source);
    comparePoses(`t=${duration}`, atEnd, poses.transformed);
  }

  // Not blank, at the end pose: analyse the canvas as screenshotted, in the page (no PNG decoder).
  await page.waitForTimeout(300);
  const canvasPng = await page.locator('#view canvas').screenshot();
  if (screenshotPath) await page.screenshot({ path: screenshotPath });
  const pixels = await page.evaluate(async ({ png, background }) => {
    const image = new Image();
    image.src = `data:image/png;base64,${png}`;
    await image.decode();
    const canvas = document.createElement('canvas');
    canvas.width = image.width;
    canvas.height = image.height;
    const context2d = canvas.getContext('2d');
    context2d.drawImage(image, 0, 0);
    const data = context2d.getImageData(0, 0, image.width, image.height).data;
    let model = 0;
    const colours = new Set();
    for (let i = 0; i < data.length; i += 4) {
      const d = Math.abs(data[i] - background[0]) + Math.abs(data[i + 1] - background[1]) + Math.abs(data[i + 2] - background[2]);
      if (d > 24) model++;
      colours.add((data[i] >> 3) << 10 | (data[i + 1] >> 3) << 5 | data[i + 2] >> 3);
    }
    return { fraction: model / (data.length / 4), colours: colours.size };
  }, { png: canvasPng.toString('base64'), background: BACKGROUND });
  if (pixels.fraction < 0.005 || pixels.colours < 16)
    fail(`the canvas looks blank: ${(100 * pixels.fraction).toFixed(1)}% model pixels, ${pixels.colours} colours`);

  // The target ghost: its toggle shows when the page holds a target model, and hides it.
  const hasTarget = await page.evaluate(() => {
    const t = document.getElementById('transformable-target').textContent.trim();
    return t.length > 0 && !t.startsWith('@');
  });
  const toggleShown = await page.evaluate(() => !document.getElementById('ghost-toggle').hidden);
  if (hasTarget !== toggleShown)
    fail(`the target toggle is ${toggleShown ? 'shown' : 'hidden'} but the page ${hasTarget ? 'holds' : 'lacks'} a target`);
  if (hasTarget) {
    await page.click('#ghost');
    await page.waitForTimeout(300);
    const without = await page.locator('#view canvas').screenshot();
    if (without.equals(canvasPng)) fail('hiding the target ghost changed nothing on the canvas');
    await page.click('#ghost');
    await page.waitForTimeout(100);
  }

  // Play from the end restarts and the scrubber moves.
  await page.click('#play');
  await page.waitForTimeout(600);
  const playing = await page.evaluate(() => Number(document.getElementById('scrubber').value));
  if (!(playing > 0 && playing < duration)) fail(`after Play the scrubber is at ${playing}`);
  await page.click('#play'); // pause again
  await page.evaluate((t) => window.transformableViewer.setTime(t), duration);

  // Hover, at the end pose: try points around the middle of the canvas until the label shows a part name.
  const box = await page.locator('#view canvas').boundingBox();
  const names = Object.keys(atEnd);
  let hovered = null;
  search: for (let r = 0; r <= 4; r++) {
    for (let i = -r; i <= r; i++) for (let j = -r; j <= r; j++) {
      if (Math.max(Math.abs(i), Math.abs(j)) !== r) continue;
      await page.mouse.move(box.x + box.width * (0.5 + 0.08 * i), box.y + box.height * (0.5 + 0.08 * j));
      const text = await page.evaluate(() => {
        const hover = document.getElementById('hover');
        return hover.hidden ? null : hover.textContent;
      });
      if (text) { hovered = text; break search; }
    }
  }
  if (!hovered) console.warn(`${viewerPath}: warning: hovering the model showed no part name`);
  else if (!names.includes(hovered)) fail(`the hover label says "${hovered}", which is no part`);

  const viewerErrors = await page.evaluate(() => window.transformableViewer.errors);
  for (const e of viewerErrors) fail(`viewer error: ${e}`);
  console.log(`${viewerPath}: ${names.length} parts, duration ${duration.toFixed(3)} s, ` +
    `${(100 * pixels.fraction).toFixed(1)}% model pixels, ${pixels.colours} colours, hover ${JSON.stringify(hovered)}` +
    `${poses ? ', poses checked' : ''}`);
} catch (e) {
  fail(e.message.split('\n')[0]);
} finally {
  await context.close();
  await rm(userDataDir, { recursive: true, force: true });
}

if (failures.length > 0) {
  for (const f of failures) console.error(`${viewerPath}: FAIL: ${f}`);
  process.exit(1);
}
console.log(`${viewerPath}: ok`);
