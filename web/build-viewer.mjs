// Builds the viewer template: bundles viewer/viewer.js with esbuild (iife, minified), minifies
// viewer/viewer.css and inlines both into viewer/template.html, giving ONE self-contained HTML
// file with the placeholders @@TRANSFORMABLE_TITLE@@ (HTML-escaped text) and
// @@TRANSFORMABLE_GLB_BASE64@@ (the glb in base64), each exactly once, for the C++ to fill in.
// The output is printable ASCII (esbuild escapes the rest) and has no "@@" elsewhere.
// Usage: node build-viewer.mjs OUT.html
import { readFile, writeFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import * as esbuild from 'esbuild';

const here = path.dirname(fileURLToPath(import.meta.url));
const PLACEHOLDERS = ['@@TRANSFORMABLE_TITLE@@', '@@TRANSFORMABLE_GLB_BASE64@@', '@@TRANSFORMABLE_TARGET_BASE64@@'];

const out = process.argv[2];
if (!out || process.argv.length > 3) {
  console.error('usage: node build-viewer.mjs OUT.html');
  process.exit(2);
}

function check(condition, message) {
  if (!condition) {
    console.error(`build-viewer: ${message}`);
    process.exit(1);
  }
}
const count = (text, part) => text.split(part).length - 1;

const bundle = await esbuild.build({
  entryPoints: [path.join(here, 'viewer', 'viewer.js')],
  bundle: true,
  format: 'iife',
  minify: true,
  target: 'es2020',
  legalComments: 'eof',
  write: false,
  logLevel: 'warning',
});
const script = bundle.outputFiles[0].text.trim();
const css = (await esbuild.transform(await readFile(path.join(here, 'viewer', 'viewer.css'), 'utf8'),
  { loader: 'css', minify: true })).code.trim();
const template = await readFile(path.join(here, 'viewer', 'template.html'), 'utf8');

// Inlined code must not end its element early, nor hold anything the C++ could take for a
// placeholder. esbuild already writes "</script" inside strings as "<\/script".
check(!/<\/script|<!--|<script/i.test(script), 'the bundle holds "</script", "<script" or "<!--"');
check(!/<\/style/i.test(css), 'the css holds "</style"');
check(!script.includes('@@') && !css.includes('@@'), 'the bundle or the css holds "@@"');
check(count(template, '<style>/*STYLE*/</style>') === 1 && count(template, '<script>/*SCRIPT*/</script>') === 1,
  'template.html needs <style>/*STYLE*/</style> and <script>/*SCRIPT*/</script> once each');

// split/join, not String.replace: the bundle is full of "$&"-like sequences.
const html = template
  .split('<style>/*STYLE*/</style>').join(`<style>${css}</style>`)
  .split('<script>/*SCRIPT*/</script>').join(`<script>${script}</script>`);
for (const p of PLACEHOLDERS) check(count(html, p) === 1, `${p} appears ${count(html, p)} times, expected once`);
check(count(html, '@@') === 2 * PLACEHOLDERS.length, 'the template holds "@@" outside the placeholders');
check(/^[\x09\x0a\x0d\x20-\x7e]*$/.test(html), 'the template is not printable ASCII'); // easy to embed in C++

await writeFile(out, html);
console.log(`build-viewer: wrote ${out} (${html.length} bytes; script ${script.length}, css ${css.length})`);
