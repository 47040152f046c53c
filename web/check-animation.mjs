// Checks that DIR/transformation.glb animates every part from report.json's source pose to
// its transformed pose, as three.js plays it (GLTFLoader.parse + AnimationMixer, no WebGL).
// Usage: node check-animation.mjs DIR
// Checks: the clip is named "transform"; there is one node per report.parts entry; at t = 0
// and t = clip duration every part node's local position and quaternion equal
// report.poses.source / report.poses.transformed within 1e-4 (quaternions up to sign); the
// clip duration equals report.planning.duration when the report has it.
// Exit status: 0 pass, 1 mismatch, 2 unreadable input.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { AnimationMixer, LoopOnce } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const TOLERANCE = 1e-4;

const dir = process.argv[2];
if (!dir || process.argv.length > 3) {
  console.error('usage: node check-animation.mjs DIR');
  process.exit(2);
}

let gltf, report;
try {
  const bytes = await readFile(path.join(dir, 'transformation.glb'));
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  gltf = await new GLTFLoader().parseAsync(buffer, '');
  report = JSON.parse(await readFile(path.join(dir, 'report.json'), 'utf8'));
} catch (e) {
  console.error(`${dir}: unreadable input: ${e.message ?? e}`);
  process.exit(2);
}

const failures = [];
const fail = (message) => failures.push(message);

// Part nodes by their glTF name (three.js sanitizes object names, e.g. "arm.L" -> "armL").
const json = gltf.parser.json;
const nodes = {};
gltf.scene.traverse((object) => {
  const index = gltf.parser.associations.get(object)?.nodes;
  if (index !== undefined) nodes[json.nodes[index].name ?? `node ${index}`] = object;
});
const nodeCount = (json.nodes ?? []).length;
const partCount = (report.parts ?? []).length;
if (nodeCount !== partCount) fail(`${nodeCount} nodes but report.parts has ${partCount} entries`);

const clip = gltf.animations.find((c) => c.name === 'transform');
if (!clip) fail(`no clip named "transform" (clips: ${gltf.animations.map((c) => JSON.stringify(c.name)).join(', ') || 'none'})`);
if (gltf.animations.length !== 1) fail(`${gltf.animations.length} clips, expected 1`);
const plannedDuration = report.planning?.duration;
if (clip && typeof plannedDuration === 'number' && Math.abs(clip.duration - plannedDuration) > TOLERANCE)
  fail(`clip duration ${clip.duration} differs from report.planning.duration ${plannedDuration}`);

const poses = report.poses;
if (!poses || !poses.source || !poses.transformed) fail('report.json has no poses.source / poses.transformed');

const maxDiff = (a, b, sign = 1) => Math.max(...a.map((v, i) => Math.abs(v - sign * b[i])));
const isVector = (v, n) => Array.isArray(v) && v.length === n && v.every(Number.isFinite);

if (clip && poses?.source && poses?.transformed) {
  const mixer = new AnimationMixer(gltf.scene);
  const action = mixer.clipAction(clip);
  action.setLoop(LoopOnce, 1);
  action.clampWhenFinished = true; // hold the last keyframe at t = duration instead of wrapping
  action.play();
  for (const [label, time, expected] of [['source', 0, poses.source], ['transformed', clip.duration, poses.transformed]]) {
    mixer.setTime(time);
    gltf.scene.updateMatrixWorld(true);
    for (const name of Object.keys(expected)) if (!(name in nodes)) fail(`poses.${label} names "${name}", which is no node`);
    for (const [name, node] of Object.entries(nodes)) {
      const want = expected[name];
      if (!want) { fail(`node "${name}" is missing from poses.${label}`); continue; }
      if (!isVector(want.translation, 3) || !isVector(want.rotation, 4)) {
        fail(`poses.${label}["${name}"] needs translation [x,y,z] and rotation [x,y,z,w]`);
        continue;
      }
      const t = node.position.toArray();
      const q = node.quaternion.toArray();
      const dt = maxDiff(t, want.translation);
      const dq = Math.min(maxDiff(q, want.rotation), maxDiff(q, want.rotation, -1));
      if (dt > TOLERANCE || dq > TOLERANCE)
        fail(`node "${name}" at t=${time} (${label}): translation ${JSON.stringify(t)} vs ${JSON.stringify(want.translation)}, ` +
             `rotation ${JSON.stringify(q)} vs ${JSON.stringify(want.rotation)} (max diff ${Math.max(dt, dq).toExponential(2)})`);
    }
  }
}

if (failures.length > 0) {
  for (const f of failures) console.error(`${dir}: ${f}`);
  process.exit(1);
}
console.log(`${dir}: ok: ${nodeCount} parts match poses.source at t=0 and poses.transformed at t=${clip.duration}`);
