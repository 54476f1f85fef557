// Turns the positions.bin that tools/godot_check.gd writes (little-endian: target
// count, surface count, per surface its vertex count and float32 rest positions,
// then per target its UTF-8 name and every surface's float32 positions at weight 1)
// into the JSON of `facebake validate FILE --external OUT.json`.
//   node tools/godot_positions.mjs positions.bin FILE.glb READER OUT.json
import fs from 'fs';

const [binPath, file, reader, outPath] = process.argv.slice(2);
if (!outPath) {
  console.error('usage: node tools/godot_positions.mjs positions.bin FILE.glb READER OUT.json');
  process.exit(2);
}
const bytes = fs.readFileSync(binPath);
const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
let at = 0;
function u32() {
  if (at + 4 > bytes.length) throw new Error(`${binPath}: truncated at byte ${at}`);
  const x = view.getUint32(at, true);
  at += 4;
  return x;
}
function floats(n) {
  if (at + 4 * n > bytes.length) throw new Error(`${binPath}: truncated at byte ${at}`);
  const out = new Array(n);
  for (let i = 0; i < n; i++) out[i] = view.getFloat32(at + 4 * i, true);
  at += 4 * n;
  return out;
}
const targets = u32();
const surfaces = u32();
const counts = [];
const base = [];
for (let s = 0; s < surfaces; s++) {
  counts.push(u32());
  base.push(floats(3 * counts[s]));
}
const samples = [];
for (let t = 0; t < targets; t++) {
  const length = u32();
  const target = new TextDecoder().decode(bytes.subarray(at, at + length));
  at += length;
  samples.push({ target, positions: counts.map((c) => floats(3 * c)) });
}
if (at !== bytes.length) throw new Error(`${binPath}: ${bytes.length - at} bytes left over`);
fs.writeFileSync(outPath, JSON.stringify({ reader, file, base, samples }));
