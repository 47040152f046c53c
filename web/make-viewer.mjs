// Fills in the viewer template as the C++ does: @@TRANSFORMABLE_TITLE@@ becomes the
// HTML-escaped title, @@TRANSFORMABLE_GLB_BASE64@@ the base64 of the glb. Both placeholders
// are located in the template first, so nothing substituted is searched again.
// @@TRANSFORMABLE_TARGET_BASE64@@ the base64 of the optional target glb (empty without one).
// Usage: node make-viewer.mjs TEMPLATE.html GLB OUT.html TITLE [TARGET_GLB]
import { readFile, writeFile } from 'node:fs/promises';

const [templatePath, glbPath, outPath, title, targetPath] = process.argv.slice(2);
if (process.argv.length !== 6 && process.argv.length !== 7) {
  console.error('usage: node make-viewer.mjs TEMPLATE.html GLB OUT.html TITLE [TARGET_GLB]');
  process.exit(2);
}

const escapeHtml = (text) => text.replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);

let template, glb, target = Buffer.alloc(0);
try {
  template = await readFile(templatePath, 'utf8');
  glb = await readFile(glbPath);
  if (targetPath) target = await readFile(targetPath);
} catch (e) {
  console.error(`make-viewer: ${e.message}`);
  process.exit(2);
}

const values = {
  '@@TRANSFORMABLE_TITLE@@': escapeHtml(title),
  '@@TRANSFORMABLE_GLB_BASE64@@': glb.toString('base64'),
  '@@TRANSFORMABLE_TARGET_BASE64@@': target.toString('base64'),
};
const pieces = template.split(/(@@TRANSFORMABLE_TITLE@@|@@TRANSFORMABLE_GLB_BASE64@@|@@TRANSFORMABLE_TARGET_BASE64@@)/);
for (const key of Object.keys(values)) {
  if (pieces.filter((p) => p === key).length !== 1) {
    console.error(`make-viewer: ${templatePath} must hold ${key} exactly once`);
    process.exit(1);
  }
}
await writeFile(outPath, pieces.map((p) => values[p] ?? p).join(''));
