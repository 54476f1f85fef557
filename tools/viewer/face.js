import * as THREE from "three";

// A canvas's renderer, scene and camera as every page draws them: sRGB output at one
// pixel per CSS pixel, a flat background colour, a perspective camera with near 0.01.
// `keep` preserves the drawing buffer, so that tests can read the pixels.
export function sceneFor(canvas, { fov, far, background, aspect = 1, keep = true }) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: keep });
  renderer.setPixelRatio(1);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(background);
  const camera = new THREE.PerspectiveCamera(fov, aspect, 0.01, far);
  return { renderer, scene, camera };
}

// What a facebake bake says about its targets, for the pages that drive them: the
// jaw in-betweens (JAW_<i>of<n>) and the muscle basis (M_<muscle>, M_<muscle>_relax),
// read from mesh.extras.facebake.targets[].pose and asset.extras.facebake.jaw_steps
// (src/write/gltf.rs).

// The jaw in-betweens and their angles: from each target's stored pose
// (pose.jaw_deg), else from jaw_steps (i/n of max_deg). null without any.
export function jawInBetweens(names, records, steps) {
  const list = [];
  names.forEach((name, index) => {
    const m = /^JAW_(\d+)of(\d+)$/.exec(name);
    if (!m) return;
    const rec = records.find((r) => r.name === name);
    let deg = rec?.pose?.jaw_deg;
    if (typeof deg !== "number" && steps) deg = (steps.max_deg * Number(m[1])) / Number(m[2]);
    if (typeof deg === "number" && deg > 0) list.push({ index, deg });
  });
  if (!list.length) return null;
  list.sort((a, b) => a.deg - b.deg);
  return { index: list.map((l) => l.index), angles: list.map((l) => l.deg), max: list[list.length - 1].deg };
}

// In-between weights for a jaw angle, as the clips blend them (src/bake/targets.rs
// JawSteps::weights): piecewise-linear between neighbouring in-betweens, rest = 0°.
export function jawWeights(jaw, deg) {
  const w = new Array(jaw.angles.length).fill(0);
  if (deg <= 0) return w;
  const a = [0, ...jaw.angles];
  let k = 1;
  while (k < a.length - 1 && deg > a[k]) k++;
  const t = Math.min((deg - a[k - 1]) / (a[k] - a[k - 1]), 1);
  if (k > 1) w[k - 2] = 1 - t;
  w[k - 1] = t;
  return w;
}

// The muscle basis: per muscle instance, its target at k_max (weight = k / k_max)
// and, where one exists, its relaxation target at k_min < 0 (weight = k / k_min).
// Returns Map(instance name -> { kind, up: {index, k}, down: {index, k} | null }).
export function muscleBasis(names, records) {
  const basis = new Map();
  records.forEach((r) => {
    const index = names.indexOf(r.name);
    const entries = Object.entries(r.pose?.contraction || {});
    if (index < 0 || !/^M_/.test(r.name) || entries.length !== 1 || r.pose?.jaw_deg) return;
    const [muscle, k] = entries[0];
    const kind = muscle.replace(/_[LR]$/, "");
    const slot = basis.get(muscle) || { kind, up: null, down: null };
    if (k > 0) slot.up = { index, k };
    else if (k < 0) slot.down = { index, k };
    basis.set(muscle, slot);
  });
  return basis;
}

// Target weights for contraction rates per kind ({kind: k}) and a jaw angle, on the
// muscle basis (both sides of a paired kind at the kind's rate).
export function poseWeights(count, basis, jaw, rates, jawDeg) {
  const w = new Float32Array(count);
  for (const slot of basis.values()) {
    const k = rates[slot.kind] || 0;
    if (k > 0 && slot.up) w[slot.up.index] += k / slot.up.k;
    else if (k < 0 && slot.down) w[slot.down.index] += k / slot.down.k;
    else if (k < 0 && slot.up) w[slot.up.index] += k / slot.up.k;
  }
  if (jaw && jawDeg > 0) jawWeights(jaw, jawDeg).forEach((x, i) => { w[jaw.index[i]] += x; });
  return w;
}

// The paper's five time patterns f(u), u in [0, 1] (src/model/timing.rs).
export const PATTERNS = {
  I: (u) => u,
  II: (u) => 1 - (1 - u) * (1 - u),
  III: (u) => u * u * (3 - 2 * u),
  IV: (u) => (1 - Math.cos(Math.PI * u)) / 2,
  V: (u) => (u < 0.5 ? 0.5 * PATTERNS.III(2 * u) : 0.5 + 0.5 * PATTERNS.III(2 * u - 1)),
};
