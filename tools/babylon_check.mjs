// Loads a baked .glb with Babylon.js's glTF loader in Node (NullEngine, no GPU) and
// checks it against the file's own glTF JSON (tools/gltf_expect.mjs): every node's
// Babylon meshes (one per glTF primitive) carry a MorphTargetManager with every
// target name exactly once, in file order; every animation is one AnimationGroup of
// the same length;
// and after seeking one group between two keys, every target's influence on every
// manager equals the glTF LINEAR weight. With OUT.json, also writes the positions of a
// few targets at weight 1 (pickTargets; Babylon stores a morph target's absolute
// positions) for `facebake validate FILE --external OUT.json`.
//   node tools/babylon_check.mjs out/facebake_head.glb [out/babylon.json]
import fs from 'fs';
import { NullEngine, Scene, LoadAssetContainerAsync, Logger, VertexBuffer, Engine, MeshoptCompression } from '@babylonjs/core';
import '@babylonjs/loaders/glTF/index.js';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';
import { expectations, ExpectError, meshFrame } from './gltf_expect.mjs';

// float32 key times and weights, interpolated in float64 by both sides.
const TOLERANCE = 1e-5;

const [file, outPath] = process.argv.slice(2);
if (!file || process.argv.length > 4) {
  console.error('usage: node tools/babylon_check.mjs FILE.glb [OUT.json]');
  process.exit(2);
}
function fail(message) {
  console.error(`babylon_check: ${file}: ${message}`);
  process.exit(1);
}

let expect;
try {
  expect = expectations(file);
} catch (e) {
  if (!(e instanceof ExpectError)) throw e;
  console.error(`babylon_check: ${e.message}`);
  process.exit(2);
}

Logger.LogLevels = Logger.WarningLogLevel | Logger.ErrorLogLevel;
// Babylon loads its meshopt decoder as a script from its CDN; in Node the same
// decoder (meshoptimizer's, as three.js ships it) is handed to it instead.
await MeshoptDecoder.ready;
MeshoptCompression._Default = {
  async decodeGltfBufferAsync(source, count, stride, mode, filter) {
    const out = new Uint8Array(count * stride);
    MeshoptDecoder.decodeGltfBuffer(out, count, stride, source, mode, filter);
    return out;
  },
  dispose() {},
};
const engine = new NullEngine();
const scene = new Scene(engine);
// Babylon reads URLs through XMLHttpRequest, which Node lacks: hand it the bytes.
const container = await LoadAssetContainerAsync(new Uint8Array(fs.readFileSync(file)), scene, { pluginExtension: '.glb' });
container.addAllToScene();

// Babylon names a node's meshes NODE (one primitive) or NODE_primitiveI (several).
const managersByNode = new Map();
for (const m of expect.meshes) {
  const own = scene.meshes.filter((b) => b.name === m.nodeName || b.name.startsWith(`${m.nodeName}_primitive`));
  if (own.length !== m.primitives) fail(`node ${m.nodeName}: ${own.length} Babylon meshes for ${m.primitives} glTF primitives`);
  for (const b of own) {
    const mtm = b.morphTargetManager;
    if (!mtm) fail(`mesh ${b.name}: no MorphTargetManager`);
    const names = Array.from({ length: mtm.numTargets }, (_, i) => mtm.getTarget(i).name);
    if (names.length !== m.targetNames.length) fail(`mesh ${b.name}: ${names.length} morph targets, the file has ${m.targetNames.length}`);
    m.targetNames.forEach((n, i) => {
      if (names[i] !== n) fail(`mesh ${b.name}: morph target ${i} is '${names[i]}', the file's targetNames[${i}] is '${n}'`);
    });
  }
  managersByNode.set(m.nodeName, own.map((b) => b.morphTargetManager));
}

const groups = scene.animationGroups;
for (const { name, duration } of expect.animations) {
  const same = groups.filter((g) => g.name === name);
  if (same.length !== 1) fail(`animation ${name}: ${same.length} AnimationGroups of that name, expected 1`);
  const seconds = same[0].to / same[0].targetedAnimations[0].animation.framePerSecond;
  if (!(Math.abs(seconds - duration) <= TOLERANCE)) fail(`animation ${name}: AnimationGroup ends at ${seconds} s, the file's last key is at ${duration} s`);
}
if (groups.length !== expect.animations.length) fail(`${groups.length} AnimationGroups for ${expect.animations.length} animations`);
const fileOrder = groups.every((g, i) => g.name === expect.animations[i].name);

// The loader starts the first group; seek the sampled one alone, paused.
function sampledInfluences(sample) {
  for (const g of groups) g.stop();
  const group = groups.find((g) => g.name === sample.clip);
  const fps = group.targetedAnimations[0].animation.framePerSecond;
  group.start(false);
  group.pause();
  group.goToFrame(sample.t * fps);
  let worst = 0;
  const managers = managersByNode.get(sample.nodeName);
  for (const mtm of managers) {
    sample.weights.forEach((w, i) => {
      const got = mtm.getTarget(i).influence;
      const error = Math.abs(got - w);
      if (!(error <= TOLERANCE)) {
        fail(`${sample.clip} at t = ${sample.t} s (frame ${sample.t * fps}): ${mtm.getTarget(i).name} influence ${got}, glTF LINEAR weight ${w}`);
      }
      worst = Math.max(worst, error);
    });
  }
  return (
    `${groups.length} AnimationGroups (${fileOrder ? 'file order' : 'not in file order'}, ${fps} frames/s); ` +
    `${sample.clip} at ${sample.t.toFixed(4)} s (keys ${sample.keys.map((k) => k.toFixed(4)).join('-')}): ` +
    `${sample.weights.length} influences × ${managers.length} managers match the LINEAR weights (max error ${worst.toExponential(1)})`
  );
}
// A primitive's vertex data as Babylon holds it: in the glTF mesh's own frame, as
// facebake validate compares it (the node's transform, such as `bake --origin
// base`'s translation, and the loader's left-handed __root__ are not applied).
function positionsReport() {
  const node = expect.meshes[0];
  const own = scene.meshes.filter((b) => b.name === node.nodeName || b.name.startsWith(`${node.nodeName}_primitive`));
  for (const b of own) {
    let n = b;
    while (n.parent && n.name !== '__root__') n = n.parent;
    if (n.name !== '__root__') fail(`mesh ${b.name}: not under the loader's __root__ node`);
  }
  const frame = meshFrame(expect.json, node.mesh);
  const base = own.map((b) => frame(Array.from(b.getVerticesData(VertexBuffer.PositionKind))));
  const samples = expect.positionTargets.map((target) => ({
    target,
    positions: own.map((b) => {
      const mtm = b.morphTargetManager;
      const t = mtm.getTarget(node.targetNames.indexOf(target));
      if (t.name !== target) fail(`mesh ${b.name}: no morph target ${target}`);
      return frame(Array.from(t.getPositions()));
    }),
  }));
  fs.writeFileSync(outPath, JSON.stringify({ reader: `Babylon.js ${Engine.Version}`, file, base, samples }));
  return `; ${samples.length} targets' positions at weight 1 -> ${outPath}`;
}

const animationReport = expect.sample ? sampledInfluences(expect.sample) : 'no animations: no influence sampled';
const meshCount = expect.meshes.reduce((s, m) => s + m.primitives, 0);
const targetCount = expect.meshes.map((m) => m.targetNames.length).join('+');
console.log(
  `babylon_check: ${file}: ${meshCount} meshes (one per primitive), ${targetCount} targets in order in every MorphTargetManager, ${animationReport}${outPath ? positionsReport() : ''}`,
);
engine.dispose();
