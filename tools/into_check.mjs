// Checks the files `cargo test --release --test into` leaves in DIR (default
// target/into-check) with the readers users load them in, under Node:
// * the Khronos glTF Validator: 0 errors on each output (warnings listed), the
//   .gltf with its buffers too;
// * three.js GLTFLoader: out/character.glb has facebake's targets on both head
//   primitives (and not on the body or hat), every clip and the user's own `Nod`;
//   each checked target at weight 1, carried by the scene graph's world matrices,
//   lands on `facebake eval` of the same pose (DIR/eval_*.obj, the file's space);
// * @pixiv/three-vrm: out/avatar.vrm (VRM 1.0) and out/avatar0.vrm (VRM 0.x) load
//   as VRMs, and their expression manager drives each of the 18 presets to its
//   baked shape (the positions of the target at weight 1; for some, eval's too).
//   node tools/into_check.mjs [DIR]
import fs from 'fs';
import path from 'path';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';
import validator from 'gltf-validator';

const dir = process.argv[2] || 'target/into-check';
const TOLERANCE_MM = 0.005;
const PRESETS = ['happy', 'angry', 'sad', 'relaxed', 'surprised', 'aa', 'ih', 'ou', 'ee', 'oh', 'blink', 'blinkLeft',
  'blinkRight', 'lookUp', 'lookDown', 'lookLeft', 'lookRight', 'neutral'];
// Target → `facebake eval` reference written by tests/into.rs.
const EVALS = ['EXPR_happiness', 'happy', 'blink', 'aa'];

function fail(message) {
  console.error(`into_check: ${message}`);
  process.exit(1);
}

async function validate(file) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: file,
    maxIssues: 100,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      try { resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri))))); } catch (e) { reject(e); }
    }),
  });
  const { numErrors, numWarnings } = report.issues;
  const codes = [...new Set(report.issues.messages.filter((m) => m.severity <= 1).map((m) => m.code))];
  console.log(`into_check: ${file}: Khronos validator ${numErrors} errors, ${numWarnings} warnings ${codes.length ? `(${codes.join(', ')})` : ''}`);
  for (const m of report.issues.messages.filter((m) => m.severity === 0)) console.log(`  error ${m.code} at ${m.pointer}: ${m.message}`);
  if (numErrors > 0) fail(`${file}: the validator reports errors`);
}

function load(file, vrm) {
  const loader = new GLTFLoader();
  // Node has no image decoder: a texture is handed back as 1×1 data.
  loader.register((parser) => ({
    name: 'into_check_images',
    async loadTexture() { return new THREE.DataTexture(new Uint8Array(4), 1, 1); },
  }));
  if (vrm) loader.register((parser) => new VRMLoaderPlugin(parser));
  const bytes = fs.readFileSync(file);
  const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) => loader.parse(data, '', resolve, reject));
}

function readObj(file) {
  return fs.readFileSync(file, 'utf8').split('\n').filter((l) => l.startsWith('v ')).map((l) => l.split(/\s+/).slice(1, 4).map(Number));
}

// The meshes with facebake's targets, and every other mesh.
function split(scene) {
  const head = [];
  const other = [];
  scene.updateMatrixWorld(true);
  scene.traverse((o) => { if (o.isMesh) (o.morphTargetDictionary && 'neutral' in o.morphTargetDictionary ? head : other).push(o); });
  return { head, other };
}

// World positions of `mesh` with its current influences (relative morph targets).
function world(mesh) {
  const pos = mesh.geometry.attributes.position.array;
  const morphs = mesh.geometry.morphAttributes.position || [];
  const w = mesh.morphTargetInfluences || [];
  const out = Float64Array.from(pos);
  for (let j = 0; j < w.length; j++) {
    if (w[j] === 0) continue;
    const d = morphs[j].array;
    for (let i = 0; i < out.length; i++) out[i] += w[j] * d[i];
  }
  const v = new THREE.Vector3();
  const e = mesh.matrixWorld.elements;
  for (let i = 0; i < out.length; i += 3) {
    v.set(out[i], out[i + 1], out[i + 2]);
    const [x, y, z] = [v.x, v.y, v.z];
    out[i] = e[0] * x + e[4] * y + e[8] * z + e[12];
    out[i + 1] = e[1] * x + e[5] * y + e[9] * z + e[13];
    out[i + 2] = e[2] * x + e[6] * y + e[10] * z + e[14];
  }
  return out;
}

function only(mesh, name) {
  mesh.morphTargetInfluences.fill(0);
  if (name !== null) mesh.morphTargetInfluences[mesh.morphTargetDictionary[name]] = 1;
}

const maxDiffMm = (a, b) => a.reduce((m, x, i) => Math.max(m, Math.abs(x - b[i])), 0) * 1000;

// Each head vertex's `facebake eval` vertex, matched at rest within 10 µm.
function matchRest(head, rest) {
  const key = (p) => p.map((x) => Math.round(x * 1e5)).join(',');
  const index = new Map();
  rest.forEach((p, i) => index.set(key(p), i));
  return head.map((m) => {
    only(m, null);
    const w = world(m);
    const out = [];
    for (let i = 0; i < w.length; i += 3) {
      const p = [w[i], w[i + 1], w[i + 2]];
      let k = index.get(key(p));
      if (k === undefined) {
        let best = Infinity;
        rest.forEach((q, j) => { const d = Math.hypot(q[0] - p[0], q[1] - p[1], q[2] - p[2]); if (d < best) { best = d; k = j; } });
        if (best > 1e-5) fail(`${m.name}: vertex ${i / 3} at rest is ${(best * 1000).toFixed(4)} mm from every vertex of facebake eval`);
      }
      out.push(k);
    }
    return out;
  });
}

function againstEval(head, matched, name, obj) {
  let worst = 0;
  head.forEach((m, h) => {
    only(m, name);
    const w = world(m);
    matched[h].forEach((k, i) => {
      for (let c = 0; c < 3; c++) worst = Math.max(worst, Math.abs(w[i * 3 + c] - obj[k][c]) * 1000);
    });
  });
  return worst;
}

// --- glTF: out/character.glb in three.js
const character = path.join(dir, 'out', 'character.glb');
await validate(path.join(dir, 'character.glb'));
await validate(character);
await validate(path.join(dir, 'gltf', 'out', 'character.gltf'));
{
  const gltf = await load(character, false);
  const { head, other } = split(gltf.scene);
  if (head.length !== 2) fail(`${character}: ${head.length} meshes carry the targets, expected the head's 2 primitives`);
  if (other.some((m) => m.morphTargetInfluences)) fail(`${character}: a mesh that is not the head has morph targets`);
  const names = gltf.parser.json.meshes[1].extras.targetNames;
  for (const m of head) for (const n of names) if (!(n in m.morphTargetDictionary)) fail(`${m.name}: target ${n} missing`);
  const clips = gltf.animations.map((a) => a.name);
  for (const want of ['Nod', 'onset_happiness', 'offset_anger']) if (!clips.includes(want)) fail(`clip ${want} missing (${clips})`);
  const rest = readObj(path.join(dir, 'eval_rest.obj'));
  const matched = matchRest(head, rest);
  const rows = EVALS.map((n) => [n, againstEval(head, matched, n, readObj(path.join(dir, `eval_${n}.obj`)))]);
  const count = head.reduce((s, m) => s + m.geometry.attributes.position.count, 0);
  console.log(`into_check: three.js ${THREE.REVISION}: ${character}: targets on ${head.length} head primitives (${count} vertices), ${names.length} targets, ${clips.length} clips incl. the user's Nod; at weight 1 against facebake eval in the file's space: ${rows.map(([n, e]) => `${n} ${e.toFixed(5)} mm`).join(', ')}`);
  for (const [n, e] of rows) if (!(e <= TOLERANCE_MM)) fail(`${character}: ${n} is ${e} mm from facebake eval`);
}

// --- VRM 1.0 and 0.x in three-vrm
for (const file of ['avatar.vrm', 'avatar0.vrm']) {
  const out = path.join(dir, 'out', file);
  await validate(out);
  const gltf = await load(out, true);
  const vrm = gltf.userData.vrm;
  if (!vrm || !vrm.expressionManager) fail(`${out}: three-vrm found no VRM or no expressions`);
  const { head } = split(vrm.scene);
  const manager = vrm.expressionManager;
  const rest = readObj(path.join(dir, 'eval_rest.obj'));
  const matched = matchRest(head, rest);
  let worst = 0;
  const evals = [];
  for (const preset of PRESETS) {
    const expression = manager.getExpression(preset);
    if (!expression) fail(`${out}: three-vrm has no expression ${preset} (${manager.expressions.map((e) => e.expressionName)})`);
    for (const e of manager.expressions) manager.setValue(e.expressionName, 0);
    manager.setValue(preset, 1);
    manager.update();
    const driven = head.map((m) => world(m));
    const influenced = head.map((m) => m.morphTargetInfluences.slice());
    head.forEach((m, h) => {
      only(m, preset);
      worst = Math.max(worst, maxDiffMm(driven[h], world(m)));
      const want = m.morphTargetInfluences;
      influenced[h].forEach((w, j) => { if (Math.abs(w - want[j]) > 1e-6) fail(`${out}: ${preset} sets target ${j} to ${w}, expected ${want[j]}`); });
    });
    if (EVALS.includes(preset)) evals.push([preset, againstEval(head, matched, preset, readObj(path.join(dir, `eval_${preset}.obj`)))]);
  }
  console.log(`into_check: three-vrm: ${out}: VRM ${vrm.meta.metaVersion}, ${PRESETS.length} presets driven by the expression manager, largest difference from the baked target ${worst.toFixed(6)} mm; against facebake eval: ${evals.map(([n, e]) => `${n} ${e.toFixed(5)} mm`).join(', ')}`);
  if (!(worst <= 1e-6)) fail(`${out}: an expression does not give its target's shape`);
  for (const [n, e] of evals) if (!(e <= TOLERANCE_MM)) fail(`${out}: ${n} is ${e} mm from facebake eval`);
}
