// The transformable web viewer: plays a part animation (transformation.glb) in the page.
// Bundled by build-viewer.mjs into viewer-template.html; it runs when that page loads. The glb
// comes base64-encoded in <script id="transformable-glb" type="application/octet-stream">,
// the title from <title>. No network: no fetch, CDN or external font.
// For tests it sets window.transformableViewer = { ready, duration, setTime(t), nodes(), errors }.
import {
  AnimationMixer, Box3, Color, DirectionalLight, HemisphereLight, MathUtils, PerspectiveCamera,
  Raycaster, Scene, Sphere, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const CLIP_NAME = 'transform';

const api = {
  ready: false,
  duration: 0,
  errors: [],
  setTime: () => {},
  nodes: () => ({}),
};
window.transformableViewer = api;

const $ = (id) => document.getElementById(id);

function reportError(error) {
  const message = String(error?.message ?? error);
  api.errors.push(message);
  $('error').textContent = message;
  $('error').hidden = false;
}
window.addEventListener('error', (event) => reportError(event.error ?? event.message));
window.addEventListener('unhandledrejection', (event) => reportError(event.reason));

function decodeBase64(text) {
  const binary = atob(text.replace(/\s+/g, ''));
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
  return bytes.buffer;
}

// The bounding box of the scene over the whole clip, sampled at its keyframe times.
function animationBounds(scene, mixer, action, clip) {
  const times = new Set([0, clip.duration]);
  for (const track of clip.tracks) for (const t of track.times) times.add(t);
  const sorted = [...times].sort((a, b) => a - b);
  const stride = Math.max(1, Math.ceil(sorted.length / 400)); // at most about 400 samples
  const box = new Box3();
  for (let i = 0; i < sorted.length; i++) {
    if (i % stride !== 0 && i !== sorted.length - 1) continue;
    action.time = sorted[i];
    mixer.update(0);
    scene.updateMatrixWorld(true);
    box.expandByObject(scene);
  }
  return box;
}

async function main() {
  const title = document.title;
  $('title').textContent = title;

  const data = $('transformable-glb').textContent.trim();
  if (!data || data.startsWith('@')) // base64 has no '@': the placeholder is still there
    throw new Error('this page holds no model (the viewer template was not filled in)');
  const gltf = await new GLTFLoader().parseAsync(decodeBase64(data), '');
  const clip = gltf.animations.find((c) => c.name === CLIP_NAME);
  if (!clip) throw new Error(`the model has no animation clip named "${CLIP_NAME}"`);

  // Part nodes by their glTF name (three.js sanitizes object names, e.g. "arm.L" -> "armL").
  const partNames = new Map(); // object -> glTF node name
  gltf.scene.traverse((object) => {
    const index = gltf.parser.associations.get(object)?.nodes;
    if (index !== undefined) partNames.set(object, gltf.parser.json.nodes[index].name ?? `node ${index}`);
  });

  const scene = new Scene();
  scene.background = new Color(0xe9ecf0);
  scene.add(gltf.scene);

  // The target model as a ghost over the transformed model, with a toggle (when there is one).
  const targetData = $('transformable-target').textContent.trim();
  if (targetData && !targetData.startsWith('@')) {
    const target = await new GLTFLoader().parseAsync(decodeBase64(targetData), '');
    target.scene.traverse((object) => {
      if (!object.isMesh) return;
      object.material = object.material.clone();
      object.material.transparent = true;
      object.material.opacity = 0.25;
      object.material.depthWrite = false;
    });
    target.scene.name = 'target';
    scene.add(target.scene);
    $('ghost-toggle').hidden = false;
    $('ghost').addEventListener('change', () => { target.scene.visible = $('ghost').checked; });
  }

  // Time is driven by hand: action.time is set and the mixer updated by 0 (no looping).
  const mixer = new AnimationMixer(gltf.scene);
  const action = mixer.clipAction(clip);
  action.play();
  const duration = clip.duration;

  const box = animationBounds(gltf.scene, mixer, action, clip);
  const centre = box.getCenter(new Vector3());
  const radius = Math.max(box.getBoundingSphere(new Sphere()).radius, 1e-3);

  const camera = new PerspectiveCamera(35, 1, radius / 100, radius * 100);
  const renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  $('view').appendChild(renderer.domElement);
  const setAspect = () => { camera.aspect = ($('view').clientWidth || 1) / ($('view').clientHeight || 1); };

  scene.add(new HemisphereLight(0xffffff, 0x5a5f66, 1.6));
  const sun = new DirectionalLight(0xffffff, 2.2);
  sun.position.copy(centre).add(new Vector3(0.6, 1.0, 0.8).multiplyScalar(radius * 4));
  sun.target.position.copy(centre);
  scene.add(sun, sun.target);

  // Frame the animation's bounding box in a three-quarter view from the front (+Z): the
  // distance at which all eight corners fit in both the vertical and the horizontal field of view.
  const direction = new Vector3(0.55, 0.4, 1).normalize();
  const right = new Vector3().crossVectors(new Vector3(0, 1, 0), direction).normalize();
  const up = new Vector3().crossVectors(direction, right);
  setAspect();
  const tanV = Math.tan(MathUtils.degToRad(camera.fov) / 2);
  const tanH = tanV * camera.aspect;
  let distance = 0;
  for (let i = 0; i < 8; i++) {
    const corner = new Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y,
      i & 4 ? box.max.z : box.min.z).sub(centre);
    const towards = corner.dot(direction);
    distance = Math.max(distance, towards + Math.abs(corner.dot(right)) / tanH, towards + Math.abs(corner.dot(up)) / tanV);
  }
  camera.position.copy(centre).addScaledVector(direction, 1.1 * distance);

  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);
  controls.enableDamping = true;

  function resize() {
    setAspect();
    camera.updateProjectionMatrix();
    renderer.setSize($('view').clientWidth, $('view').clientHeight);
  }
  window.addEventListener('resize', resize);
  resize();

  // Playback and the time controls.
  const scrubber = $('scrubber');
  scrubber.min = '0';
  scrubber.max = String(duration);
  scrubber.step = 'any'; // every time in [0, duration], the end included
  let time = 0;
  let playing = false;

  function showTime(t) {
    time = Math.min(Math.max(t, 0), duration);
    action.time = time;
    mixer.update(0);
    scrubber.value = String(time);
    $('time').textContent = `${time.toFixed(2)} / ${duration.toFixed(2)} s`;
  }
  function setPlaying(on) {
    playing = on;
    $('play').textContent = on ? 'Pause' : 'Play';
  }
  $('play').addEventListener('click', () => {
    if (!playing && time >= duration) showTime(0);
    setPlaying(!playing);
  });
  scrubber.addEventListener('input', () => {
    setPlaying(false);
    showTime(Number(scrubber.value));
  });

  // The hovered part's name, by ray casting from the mouse.
  const raycaster = new Raycaster();
  const pointer = new Vector2();
  const hover = $('hover');
  renderer.domElement.addEventListener('pointermove', (event) => {
    const rect = renderer.domElement.getBoundingClientRect();
    pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
    raycaster.setFromCamera(pointer, camera);
    let object = raycaster.intersectObject(gltf.scene, true)[0]?.object;
    while (object && !partNames.has(object)) object = object.parent;
    hover.hidden = !object;
    if (object) {
      hover.textContent = partNames.get(object);
      hover.style.left = `${event.clientX - rect.left + 14}px`;
      hover.style.top = `${event.clientY - rect.top + 14}px`;
    }
  });
  renderer.domElement.addEventListener('pointerleave', () => { hover.hidden = true; });

  api.duration = duration;
  api.setTime = (t) => { setPlaying(false); showTime(Number(t)); };
  api.nodes = () => {
    const result = {};
    for (const [object, name] of partNames)
      result[name] = { translation: object.position.toArray(), rotation: object.quaternion.toArray() };
    return result;
  };

  let last = performance.now();
  renderer.setAnimationLoop((now) => {
    const dt = Math.min((now - last) / 1000, 0.1);
    last = now;
    if (playing) {
      showTime(time + dt);
      if (time >= duration) setPlaying(false);
    }
    controls.update();
    renderer.render(scene, camera);
  });

  showTime(0);
  renderer.render(scene, camera);
  api.ready = true;
  setPlaying(true);
}

function start() {
  main().catch(reportError);
}
if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
else start();
