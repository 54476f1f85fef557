// What an engine must show for a baked .glb, read straight from its glTF JSON and
// binary chunk (no glTF library): for every node whose mesh has morph targets, the
// target names (mesh.extras.targetNames) and primitive count; every animation's
// name and duration (its last key time over all channels); and, unless the file has
// no animations, one sampled weight vector: the LINEAR weights channel and key interval
// where some target's weight changes most, at 37 % of that interval (between keys,
// away from the midpoint), interpolated as glTF 2.0 §3.11 defines LINEAR.
// `positionTargets` names the few targets whose morphed positions at weight 1 every
// engine check writes for `facebake validate --external` (pickTargets).
// tools/babylon_check.mjs and tools/threejs_check.mjs import it; tools/godot_check.sh runs it as
//   node tools/gltf_expect.mjs FILE.glb OUT.json
import fs from 'fs';
import { fileURLToPath } from 'url';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';

// EXT_meshopt_compression views are decoded with meshoptimizer's decoder.
await MeshoptDecoder.ready;

// Position of the sample inside its key interval (0 = left key, 1 = right key).
export const SAMPLE_FRACTION = 0.37;

export class ExpectError extends Error {}

// The targets whose positions at weight 1 the engine checks compare with the model:
// EXPR_happiness when the file has it, and the first, a third of the way, two thirds
// and the last target (tools/blender_check.py picks the same).
export function pickTargets(names) {
  const n = names.length;
  const at = [names.indexOf('EXPR_happiness'), 0, Math.floor(n / 3), Math.floor((2 * n) / 3), n - 1];
  return [...new Set(at.filter((i) => i >= 0 && i < n))].map((i) => names[i]);
}

function glbChunks(file, bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.byteLength < 20 || view.getUint32(0, true) !== 0x46546c67) {
    throw new ExpectError(`${file}: not a binary glTF (.glb): no 'glTF' magic`);
  }
  const total = Math.min(view.getUint32(8, true), bytes.byteLength);
  let json;
  let bin;
  for (let at = 12; at + 8 <= total;) {
    const length = view.getUint32(at, true);
    const type = view.getUint32(at + 4, true);
    if (at + 8 + length > total) throw new ExpectError(`${file}: chunk at byte ${at} runs past the end`);
    const body = bytes.subarray(at + 8, at + 8 + length);
    if (type === 0x4e4f534a) {
      try {
        json = JSON.parse(new TextDecoder().decode(body));
      } catch (e) {
        throw new ExpectError(`${file}: JSON chunk: ${e.message}`);
      }
    }
    else if (type === 0x004e4942) bin = body;
    at += 8 + length;
  }
  if (!json) throw new ExpectError(`${file}: no JSON chunk`);
  return { json, bin };
}

// Component readers and the glTF normalization of integer components (§3.11).
const COMPONENTS = {
  5120: { size: 1, get: (v, o) => v.getInt8(o), norm: (x) => Math.max(x / 127, -1) },
  5121: { size: 1, get: (v, o) => v.getUint8(o), norm: (x) => x / 255 },
  5122: { size: 2, get: (v, o) => v.getInt16(o, true), norm: (x) => Math.max(x / 32767, -1) },
  5123: { size: 2, get: (v, o) => v.getUint16(o, true), norm: (x) => x / 65535 },
  5126: { size: 4, get: (v, o) => v.getFloat32(o, true), norm: (x) => x },
};

// The bytes of bufferView `index` (decoded when it is EXT_meshopt_compression's)
// as { bin, start, end, stride }, inside the GLB binary chunk.
function viewBytes(where, json, chunk, index) {
  let bv = json.bufferViews?.[index];
  let bin = chunk;
  const meshopt = bv?.extensions?.EXT_meshopt_compression;
  if (meshopt && bin && meshopt.buffer === 0) {
    const out = new Uint8Array(meshopt.count * meshopt.byteStride);
    const source = bin.subarray(meshopt.byteOffset || 0, (meshopt.byteOffset || 0) + meshopt.byteLength);
    MeshoptDecoder.decodeGltfBuffer(out, meshopt.count, meshopt.byteStride, source, meshopt.mode, meshopt.filter);
    bin = out;
    bv = { buffer: 0, byteOffset: 0, byteLength: out.length, byteStride: bv.byteStride };
  }
  if (!bv || bv.buffer !== 0 || !bin) throw new ExpectError(`${where}.bufferView: not in the GLB binary chunk`);
  const start = bv.byteOffset || 0;
  return { view: new DataView(bin.buffer, bin.byteOffset, bin.byteLength), start, end: Math.min(bin.byteLength, start + bv.byteLength), stride: bv.byteStride };
}

// A SCALAR accessor's values as glTF defines them: its bufferView (zeros without
// one), then its sparse entries.
function readScalars(file, json, chunk, index) {
  const where = `${file}: accessors[${index}]`;
  const a = json.accessors?.[index];
  if (!a) throw new ExpectError(`${where}: missing`);
  if (a.type !== 'SCALAR') throw new ExpectError(`${where}.type: ${a.type}, expected SCALAR`);
  const c = COMPONENTS[a.componentType];
  if (!c || (a.componentType !== 5126 && !a.normalized)) {
    throw new ExpectError(`${where}.componentType: ${a.componentType}, expected FLOAT or a normalized integer`);
  }
  if (!(a.count >= 1)) throw new ExpectError(`${where}.count: ${a.count}`);
  const out = new Float64Array(a.count);
  if (a.bufferView !== undefined) {
    const v = viewBytes(where, json, chunk, a.bufferView);
    const stride = v.stride || c.size;
    const start = v.start + (a.byteOffset || 0);
    if (start + stride * (a.count - 1) + c.size > v.end) {
      throw new ExpectError(`${where}.count: ${a.count} values do not fit bufferViews[${a.bufferView}]`);
    }
    for (let i = 0; i < a.count; i++) out[i] = c.norm(c.get(v.view, start + i * stride));
  } else if (!a.sparse) {
    throw new ExpectError(`${where}: neither a bufferView nor sparse values`);
  }
  if (a.sparse) {
    const s = a.sparse;
    const ic = COMPONENTS[s.indices?.componentType] ?? (s.indices?.componentType === 5125 ? { size: 4, get: (v, o) => v.getUint32(o, true) } : null);
    if (!ic || !(s.count >= 1 && s.count <= a.count)) throw new ExpectError(`${where}.sparse: count ${s.count} or indices componentType ${s.indices?.componentType}`);
    const iv = viewBytes(`${where}.sparse.indices`, json, chunk, s.indices.bufferView);
    const vv = viewBytes(`${where}.sparse.values`, json, chunk, s.values.bufferView);
    const i0 = iv.start + (s.indices.byteOffset || 0);
    const v0 = vv.start + (s.values.byteOffset || 0);
    if (i0 + ic.size * s.count > iv.end || v0 + c.size * s.count > vv.end) throw new ExpectError(`${where}.sparse: entries do not fit their bufferViews`);
    for (let k = 0; k < s.count; k++) {
      const i = ic.get(iv.view, i0 + k * ic.size);
      if (i >= a.count) throw new ExpectError(`${where}.sparse: index ${i} beyond count ${a.count}`);
      out[i] = c.norm(c.get(vv.view, v0 + k * c.size));
    }
  }
  return out;
}

// The weight vector of a LINEAR sampler at time t, for n targets (keys clamp at the ends).
function linearWeights(times, values, n, t) {
  let k = 0;
  while (k + 2 < times.length && times[k + 1] <= t) k++;
  if (times.length === 1 || t <= times[0]) return Array.from(values.subarray(0, n));
  const u = Math.min(1, (t - times[k]) / (times[k + 1] - times[k]));
  const w = [];
  for (let j = 0; j < n; j++) w.push(values[k * n + j] + (values[(k + 1) * n + j] - values[k * n + j]) * u);
  return w;
}

export function expectations(file) {
  let bytes;
  try {
    bytes = new Uint8Array(fs.readFileSync(file));
  } catch (e) {
    throw new ExpectError(`${file}: cannot be read (${e.code || e.message})`);
  }
  const { json, bin } = glbChunks(file, bytes);
  const meshes = [];
  (json.nodes || []).forEach((node, i) => {
    const mesh = json.meshes?.[node.mesh];
    const targets = mesh?.primitives?.[0]?.targets?.length || 0;
    if (!targets) return;
    const names = mesh.extras?.targetNames;
    if (!Array.isArray(names) || names.length !== targets) {
      throw new ExpectError(`${file}: meshes[${node.mesh}].extras.targetNames: ${names?.length ?? 'none'} names for ${targets} targets`);
    }
    const seen = new Set();
    for (const n of names) {
      if (seen.has(n)) throw new ExpectError(`${file}: meshes[${node.mesh}].extras.targetNames: '${n}' twice`);
      seen.add(n);
    }
    meshes.push({ node: i, mesh: node.mesh, nodeName: node.name ?? `node${i}`, primitives: mesh.primitives.length, targetNames: names });
  });
  if (!meshes.length) throw new ExpectError(`${file}: no node has a mesh with morph targets`);
  const animations = (json.animations || []).map((a, i) => ({ name: a.name ?? `animation_${i}`, duration: 0 }));
  let best;
  (json.animations || []).forEach((anim, ai) => {
    for (const ch of anim.channels || []) {
      const sampler = anim.samplers?.[ch.sampler];
      if (!sampler) throw new ExpectError(`${file}: animations[${ai}] (${animations[ai].name}): channel sampler ${ch.sampler} missing`);
      const times = readScalars(file, json, bin, sampler.input);
      animations[ai].duration = Math.max(animations[ai].duration, times[times.length - 1]);
      const owner = meshes.find((m) => m.node === ch.target?.node);
      if (ch.target?.path !== 'weights' || !owner || (sampler.interpolation ?? 'LINEAR') !== 'LINEAR') continue;
      const values = readScalars(file, json, bin, sampler.output);
      const n = owner.targetNames.length;
      if (values.length !== times.length * n) {
        throw new ExpectError(`${file}: animations[${ai}] (${animations[ai].name}): ${values.length} weights for ${times.length} keys × ${n} targets`);
      }
      for (let k = 0; k + 1 < times.length; k++) {
        if (!(times[k + 1] > times[k])) continue;
        for (let j = 0; j < n; j++) {
          const change = Math.abs(values[(k + 1) * n + j] - values[k * n + j]);
          if (!best || change > best.change) best = { change, ai, owner, times, values, k, j };
        }
      }
    }
  });
  const positionTargets = pickTargets(meshes[0].targetNames);
  if (!animations.length) return { file, json, meshes, animations, sample: null, positionTargets };
  if (!best || best.change === 0) throw new ExpectError(`${file}: no LINEAR weights channel whose weights change between keys (the sampled influence is checked on LINEAR channels only)`);
  const { ai, owner, times, values, k, j } = best;
  const t = times[k] + SAMPLE_FRACTION * (times[k + 1] - times[k]);
  const sample = {
    clip: animations[ai].name,
    nodeName: owner.nodeName,
    t,
    keys: [times[k], times[k + 1]],
    target: owner.targetNames[j],
    weights: linearWeights(times, values, owner.targetNames.length, t),
  };
  return { file, json, meshes, animations, sample, positionTargets };
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const [file, out] = process.argv.slice(2);
  if (!file || !out) {
    console.error('usage: node tools/gltf_expect.mjs FILE.glb OUT.json');
    process.exit(2);
  }
  try {
    fs.writeFileSync(out, JSON.stringify(expectations(file)));
  } catch (e) {
    if (!(e instanceof ExpectError)) throw e;
    console.error(`gltf_expect: ${e.message}`);
    process.exit(2);
  }
}

// KHR_mesh_quantization's dequantization is the node's transform: the positions of
// a quantized file's mesh are compared after its node's transform less the
// translation `bake --origin` placed it by (asset.extras.facebake.placement), as
// facebake validate reads them; other files in the mesh's own frame. Returns a
// function of a flat xyz array.
export function meshFrame(json, mesh) {
  const node = (json.nodes || []).find((n) => n.mesh === mesh);
  if (!node || !(json.extensionsUsed || []).includes('KHR_mesh_quantization')) return (flat) => flat;
  const placed = json.asset?.extras?.facebake?.placement ?? [0, 0, 0];
  const m = node.matrix;
  const place = m
    ? (p) => [0, 1, 2].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r] - placed[r])
    : (p) => {
      const s = node.scale ?? [1, 1, 1];
      const [x, y, z, w] = node.rotation ?? [0, 0, 0, 1];
      const t = (node.translation ?? [0, 0, 0]).map((x, i) => x - placed[i]);
      const v = [p[0] * s[0], p[1] * s[1], p[2] * s[2]];
      const c = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])];
      return [
        v[0] + w * c[0] + (y * c[2] - z * c[1]) + t[0],
        v[1] + w * c[1] + (z * c[0] - x * c[2]) + t[1],
        v[2] + w * c[2] + (x * c[1] - y * c[0]) + t[2],
      ];
    };
  return (flat) => {
    const out = new Array(flat.length);
    for (let i = 0; i + 2 < flat.length; i += 3) {
      const p = place([flat[i], flat[i + 1], flat[i + 2]]);
      out[i] = p[0]; out[i + 1] = p[1]; out[i + 2] = p[2];
    }
    return out;
  };
}
