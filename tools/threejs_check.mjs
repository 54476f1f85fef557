// Loads a baked file with three.js's GLTFLoader in Node (no browser), checks that
// every target name is in each mesh's morphTargetDictionary, every clip is an
// AnimationClip and every textured material gets its map (the eyes' iris: a PNG,
// read on texture coordinates), then sets a few targets to weight 1 (pickTargets) and
// plays clips with an AnimationMixer, and writes the resulting vertex positions for
// `facebake validate FILE --external OUT.json` to compare with direct evaluation of
// the model.
//   node tools/threejs_check.mjs out/facebake_head.glb out/threejs_positions.json
import fs from 'fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';
import { pickTargets, meshFrame } from './gltf_expect.mjs';

const [file, outPath] = process.argv.slice(2);
if (!file || !outPath) {
  console.error('usage: node tools/threejs_check.mjs FILE.glb OUT.json');
  process.exit(2);
}
const bytes = fs.readFileSync(file);
const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);

function fail(message) {
  console.error(`threejs_check: ${file}: ${message}`);
  process.exit(1);
}

// Node has no image decoder: textures come through this plugin, which records the
// image bytes GLTFLoader resolves for each texture and hands back a 1×1 texture.
const images = [];
const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder).register((parser) => ({
  name: 'facebake_image_bytes',
  async loadTexture(index) {
    const image = parser.json.images[parser.json.textures[index].source];
    const bytes = new Uint8Array(await parser.getDependency('bufferView', image.bufferView));
    images.push({ index, mimeType: image.mimeType, bytes });
    const texture = new THREE.DataTexture(new Uint8Array(4), 1, 1);
    texture.userData.facebakeTexture = index;
    return texture;
  },
}));

// "Width × height" of a PNG, from its signature and IHDR chunk, or null.
function pngSize(b) {
  const signature = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
  if (b.length < 24 || signature.some((x, i) => b[i] !== x)) return null;
  if (String.fromCharCode(...b.slice(12, 16)) !== 'IHDR') return null;
  const v = new DataView(b.buffer, b.byteOffset);
  return [v.getUint32(16), v.getUint32(20)];
}

loader.parse(data, '', async (gltf) => {
  const json = gltf.parser.json;
  // Every material with a base colour texture got it as its map, on meshes with UVs.
  let textured = 0;
  const live0 = [];
  gltf.scene.traverse((o) => { if (o.isMesh) live0.push(o); });
  for (const m of live0) {
    const def = (json.materials || [])[gltf.parser.associations.get(m.material)?.materials ?? -1];
    const wanted = def?.pbrMetallicRoughness?.baseColorTexture;
    if (wanted === undefined) continue;
    if (m.material.map?.userData.facebakeTexture !== wanted.index) fail(`${m.name}: material ${def.name} lost its base colour texture`);
    if (!m.geometry.attributes.uv) fail(`${m.name}: textured but without texture coordinates`);
    textured++;
  }
  for (const im of images) {
    const size = pngSize(im.bytes);
    if (im.mimeType !== 'image/png' || !size) fail(`texture ${im.index}: not a PNG (${im.mimeType})`);
    im.size = size;
  }
  if ((json.textures || []).length && textured === 0) fail('the file has textures but no mesh got one');
  const textureNote = images.map((im) => `${im.size[0]}×${im.size[1]} PNG`).join(', ');
  const names = json.meshes[0].extras.targetNames;
  const head = await gltf.parser.getDependency('mesh', 0);
  const meshes = head.isMesh ? [head] : head.children.filter((c) => c.isMesh);
  for (const m of meshes) {
    for (const n of names) {
      if (!(n in m.morphTargetDictionary)) fail(`${m.name}: target ${n} missing from morphTargetDictionary`);
    }
  }
  const clipNames = gltf.animations.map((a) => a.name);
  for (const a of json.animations || []) {
    if (!clipNames.includes(a.name)) fail(`clip ${a.name} not loaded as an AnimationClip`);
  }
  // The scene graph holds the same meshes the mixer animates.
  const scene = gltf.scene;
  const live = [];
  scene.traverse((o) => { if (o.isMesh) live.push(o); });
  // Values as glTF defines them (normalized integers of a quantized file divided
  // out), in the frame facebake validate compares (meshFrame).
  const frame = meshFrame(json, 0);
  const values = (a) => {
    const out = new Float64Array(a.count * 3);
    for (let i = 0; i < a.count; i++) {
      out[3 * i] = a.getX(i); out[3 * i + 1] = a.getY(i); out[3 * i + 2] = a.getZ(i);
    }
    return out;
  };
  const base = live.map((m) => frame(Array.from(values(m.geometry.attributes.position))));
  const picks = ['onset_happiness', 'offset_surprise', 'emotion_01_surprise', 'emotion_33_determination', 'timeline_story']
    .filter((n) => clipNames.includes(n));
  // Vertex positions of every live mesh with its current morphTargetInfluences.
  const morphed = () => live.map((m) => {
    const morphs = m.geometry.morphAttributes.position;
    const w = m.morphTargetInfluences;
    const out = values(m.geometry.attributes.position);
    if (!m.geometry.morphTargetsRelative) fail('expected relative morph targets');
    for (let j = 0; j < w.length; j++) {
      if (w[j] === 0) continue;
      const d = values(morphs[j]);
      for (let i = 0; i < out.length; i++) out[i] += w[j] * d[i];
    }
    return frame(Array.from(out));
  });
  const samples = [];
  for (const target of pickTargets(names)) {
    for (const m of live) m.morphTargetInfluences.fill(0)[m.morphTargetDictionary[target]] = 1;
    samples.push({ target, positions: morphed() });
  }
  for (const m of live) m.morphTargetInfluences.fill(0);
  for (const name of picks) {
    const clip = THREE.AnimationClip.findByName(gltf.animations, name);
    const times = [0.13, 0.37, 0.5, 0.71, 0.94].map((f) => f * clip.duration);
    for (const t of times) {
      const mixer = new THREE.AnimationMixer(scene);
      const action = mixer.clipAction(clip);
      action.setLoop(THREE.LoopOnce, 1);
      action.clampWhenFinished = true;
      action.play();
      mixer.setTime(t);
      samples.push({ clip: name, t, positions: morphed() });
      mixer.stopAllAction();
    }
  }
  fs.writeFileSync(outPath, JSON.stringify({ reader: `three.js ${THREE.REVISION}`, file, base, samples }));
  console.log(`threejs_check: ${file}: ${meshes.length} meshes, ${names.length} targets in every morphTargetDictionary, ${clipNames.length} clips; ${textured} textured meshes (${textureNote || 'no textures'}); ${samples.length} position samples (targets at weight 1, mixer times) -> ${outPath}`);
}, (err) => fail(String(err)));
