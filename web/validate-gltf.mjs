// Runs the Khronos glTF validator (npm gltf-validator, validateBytes) on .glb/.gltf files.
// Usage: node validate-gltf.mjs FILE.glb...
// Prints one line per file with numErrors/numWarnings/numInfos, then one indented line per
// error or warning (severity, code, pointer, message). Nothing is ignored or overridden.
// Exit status: 0 all clean, 1 some file has errors or warnings, 2 a file is unreadable.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const SEVERITY = ['error', 'warning', 'info', 'hint'];

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate-gltf.mjs FILE.glb...');
  process.exit(2);
}

let status = 0;
for (const file of files) {
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(file));
  } catch (e) {
    console.error(`${file}: unreadable: ${e.message}`);
    status = 2;
    continue;
  }
  let report;
  try {
    report = await validator.validateBytes(bytes, {
      uri: path.basename(file),
      maxIssues: 0, // no limit
      // .glb files here are self-contained: any external reference is itself a problem.
      externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
    });
  } catch (e) {
    console.error(`${file}: the validator failed: ${e.message ?? e}`);
    status = 2;
    continue;
  }
  const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
  console.log(`${file}: numErrors=${numErrors} numWarnings=${numWarnings} numInfos=${numInfos} numHints=${numHints}`);
  for (const m of messages) {
    if (m.severity > 1) continue;
    console.log(`  ${SEVERITY[m.severity]} ${m.code} at ${m.pointer ?? '(file)'}: ${m.message}`);
  }
  if ((numErrors > 0 || numWarnings > 0) && status === 0) status = 1;
}
process.exit(status);
