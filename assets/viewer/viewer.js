// facebake viewer: a baked .glb with a slider per morph target (grouped as the file
// groups them), its clips with transport and a plot of the weights over time, a
// heat map of the distance moved, camera presets and a crease-revealing key light.
// Reads what facebake writes: mesh.extras.targetNames, mesh.extras.facebake.targets
// (name, set, pose), animations[].extras.facebake.clip and
// asset.extras.facebake.jaw_steps (src/write/gltf.rs).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { jawInBetweens, jawWeights, sceneFor } from "./face.js";

const $ = (id) => document.getElementById(id);
const HEAT = new THREE.Color(0.95, 0.05, 0.02);
const PLOT_SAMPLES = 300;
const PLOT_COLORS = ["#f6c445", "#5ec2f0", "#f27c7c", "#8be08b", "#c59af7", "#f59e4c", "#62e0c8", "#e97bd0", "#b8c46b", "#9fb4ff"];

// ---------- renderer, scene, lights ----------
const canvas = $("view");
const { renderer, scene, camera } = sceneFor(canvas, { fov: 24, far: 20, background: 0x3a3e46 });
renderer.toneMapping = THREE.NeutralToneMapping;
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = false;
controls.addEventListener("change", () => { state.redraw = true; });

// Key from above-left-front, a weak cool fill, a rim from behind; "raking" moves
// the key low and to the side so it grazes the skin and creases cast shading.
const hemi = new THREE.HemisphereLight(0xdde6ff, 0x40362e, 0.55);
const key = new THREE.DirectionalLight(0xfff2e2, 2.6);
const fill = new THREE.DirectionalLight(0xcad8ff, 0.45);
const rim = new THREE.DirectionalLight(0xffffff, 0.9);
scene.add(hemi, key, fill, rim, key.target, fill.target, rim.target);

function placeLights(center, size, raking) {
  const d = size * 4;
  if (raking) key.position.set(center.x + d, center.y + d * 0.15, center.z + d * 0.35);
  else key.position.set(center.x + d * 0.55, center.y + d * 0.7, center.z + d);
  key.intensity = raking ? 3.2 : 2.6;
  hemi.intensity = raking ? 0.25 : 0.55;
  fill.position.set(center.x - d, center.y, center.z + d * 0.5);
  rim.position.set(center.x - d * 0.3, center.y + d * 0.5, center.z - d);
  for (const l of [key, fill, rim]) l.target.position.copy(center);
}

// ---------- state ----------
const state = {
  names: [], // target names, in file order
  weights: new Float32Array(0),
  meshes: [], // three.js meshes (one per primitive)
  jaw: null, // { angles: [deg per in-between], index: [target index per in-between], max }
  jawDeg: 0,
  sliders: [], // per target: { input, val, row }
  jawSlider: null,
  clips: [], // { name, clip (THREE.AnimationClip), interp, duration, plot }
  clip: null,
  playing: false,
  time: 0,
  loop: true,
  speed: 1,
  heat: false,
  raking: false,
  dirty: true,
  frame: { center: new THREE.Vector3(), size: 0.2, points: [] },
  root: null,
  frames: 0, // frames drawn
  redraw: true, // the view needs drawing (rendering is on demand)
  clock: [0, 0], // [clip time, page time in ms] at the last playing tick
};

// What the test reads (tools/viewer_check.mjs) and a console user can drive.
const api = {
  ready: false,
  error: null,
  loadMs: null,
  loads: 0, // files opened so far
  get targets() { return state.names.slice(); },
  get clips() { return state.clips.map((c) => c.name); },
  get groups() { return [...document.querySelectorAll("#groups details")].map((d) => ({ title: d.dataset.title, targets: [...d.querySelectorAll(".slider")].map((r) => r.dataset.name) })); },
  get frames() { return state.frames; },
  get clock() { return state.clock.slice(); },
  get time() { return state.time; },
  get playing() { return state.playing; },
  weights: () => Array.from(state.weights),
  setJaw: (deg) => setJaw(deg),
  select: (name) => selectClip(state.clips.find((c) => c.name === name)),
  play: () => setPlaying(true),
  seek: (t) => { setPlaying(false); if (state.clip) showClipAt(t); },
  pause: () => setPlaying(false),
  camera: (name) => setCamera(name),
  snapshots: new Map(),
  // Reads the canvas (after rendering the current state) into a named snapshot.
  snapshot(name) {
    render();
    const gl = renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    this.snapshots.set(name, { w, h, px });
    return { w, h };
  },
  // Pixels whose colour differs by more than `tol` (any channel) between two
  // snapshots, and their bounding box in canvas pixels (top-left origin).
  diff(a, b, tol = 8) {
    const A = this.snapshots.get(a), B = this.snapshots.get(b);
    let changed = 0, x0 = Infinity, y0 = Infinity, x1 = -1, y1 = -1;
    for (let i = 0; i < A.px.length; i += 4) {
      if (Math.abs(A.px[i] - B.px[i]) > tol || Math.abs(A.px[i + 1] - B.px[i + 1]) > tol || Math.abs(A.px[i + 2] - B.px[i + 2]) > tol) {
        changed++;
        const p = i / 4, x = p % A.w, y = A.h - 1 - Math.floor(p / A.w);
        x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      }
    }
    return { changed, box: changed ? [x0, y0, x1, y1] : null, total: A.w * A.h };
  },
  // The screen rectangle (canvas pixels, top-left origin) of the vertices that
  // target `name` moves, at rest and displaced, `margin` pixels wider.
  movedRect(name, margin = 4) {
    const i = state.names.indexOf(name);
    const w = canvas.width, h = canvas.height;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    const p = new THREE.Vector3();
    for (const m of state.meshes) {
      const delta = m.geometry.morphAttributes.position?.[i];
      if (!delta) continue;
      const base = m.geometry.attributes.position;
      for (let v = 0; v < base.count; v++) {
        const dx = delta.getX(v), dy = delta.getY(v), dz = delta.getZ(v);
        if (Math.hypot(dx, dy, dz) < 1e-6) continue;
        for (const k of [0, 1]) {
          p.fromBufferAttribute(base, v).add(new THREE.Vector3(dx * k, dy * k, dz * k)).applyMatrix4(m.matrixWorld).project(camera);
          const x = ((p.x + 1) / 2) * w, y = ((1 - p.y) / 2) * h;
          x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
        }
      }
    }
    return [x0 - margin, y0 - margin, x1 + margin, y1 + margin];
  },
  // The head's screen rectangle in canvas pixels (top-left origin), from its framing
  // points, not clamped to the canvas; with the canvas size.
  headRect() {
    const w = canvas.width, h = canvas.height;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    const p = new THREE.Vector3();
    for (const q of state.frame.points) {
      p.copy(q).project(camera);
      const x = ((p.x + 1) / 2) * w, y = ((1 - p.y) / 2) * h;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    return { rect: [x0, y0, x1, y1], width: w, height: h };
  },
  // The skin's screen rectangle in canvas pixels (top-left origin).
  faceRect() {
    const skin = state.meshes.find((m) => m.userData.group === "skin") || state.meshes[0];
    const box = new THREE.Box3().setFromObject(skin);
    const w = canvas.width, h = canvas.height;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (let i = 0; i < 8; i++) {
      const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y, i & 4 ? box.max.z : box.min.z).project(camera);
      const x = ((p.x + 1) / 2) * w, y = ((1 - p.y) / 2) * h;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    return [Math.max(0, x0), Math.max(0, y0), Math.min(w - 1, x1), Math.min(h - 1, y1)];
  },
};
window.facebake = api;

// ---------- loading ----------
const loader = new GLTFLoader();
const params = new URLSearchParams(location.search);

function showMessage(text) {
  $("message").hidden = !text;
  $("message").textContent = text || "";
}

function load(source, label) {
  $("file").textContent = `loading ${label}…`;
  const done = (gltf) => {
    try {
      setup(gltf, label);
      if (!api.loads) api.loadMs = performance.now(); // since navigation start
      api.loads++;
      api.ready = true;
    } catch (e) {
      fail(e);
    }
  };
  const fail = (e) => {
    api.error = String(e && e.message ? e.message : e);
    $("file").textContent = `could not open ${label}`;
    showMessage(`${api.error} — drop a baked .glb on the page, or run \`facebake view FILE\`.`);
    api.ready = true;
  };
  // The whole file first (one fetch read to its end), then the loader parses it. The
  // server names the file it serves in Content-Disposition (`facebake view FILE`).
  const bytes = typeof source === "string"
    ? fetch(source).then((r) => {
      if (!r.ok) throw new Error(`${source}: HTTP ${r.status}`);
      label = servedName(r.headers.get("Content-Disposition")) || label;
      $("file").textContent = `loading ${label}…`;
      return r.arrayBuffer();
    })
    : Promise.resolve(source);
  bytes.then((b) => loader.parse(b, "", done, fail)).catch(fail);
}

// The file name in a Content-Disposition header: RFC 6266's filename*=UTF-8''…
// (percent-encoded), else filename="…".
function servedName(header) {
  if (!header) return null;
  const star = /filename\*\s*=\s*UTF-8''([^;]+)/i.exec(header);
  if (star) {
    try { return decodeURIComponent(star[1].trim()); } catch { /* fall through */ }
  }
  const plain = /filename\s*=\s*"([^"]*)"/i.exec(header);
  return plain ? plain[1] : null;
}

function setup(gltf, label) {
  const json = gltf.parser.json;
  const meshDef = (json.meshes || [])[0];
  if (!meshDef) throw new Error(`${label}: no mesh`);
  if (state.root) scene.remove(state.root);
  setPlaying(false);
  state.root = gltf.scene;
  scene.add(gltf.scene);
  state.meshes = [];
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const assoc = gltf.parser.associations.get(o);
    const prim = assoc && meshDef.primitives[assoc.primitives];
    o.userData.group = prim?.extras?.facebake?.group || o.name;
    o.userData.material = o.material;
    o.userData.colors = o.geometry.attributes.color || null;
    state.meshes.push(o);
  });
  const morphed = state.meshes.find((m) => m.morphTargetDictionary);
  const names = meshDef.extras?.targetNames || (morphed ? Object.keys(morphed.morphTargetDictionary).sort((a, b) => morphed.morphTargetDictionary[a] - morphed.morphTargetDictionary[b]) : []);
  state.names = names;
  state.weights = new Float32Array(names.length);
  const records = meshDef.extras?.facebake?.targets || [];
  state.jaw = jawInBetweens(names, records, json.asset?.extras?.facebake?.jaw_steps);
  state.jawDeg = 0;
  buildSliders(names, records);
  buildClips(gltf.animations, json.animations || []);
  frameFace();
  resize();
  setCamera("front");
  const prov = json.asset?.extras?.facebake;
  $("file").textContent = `${label} · ${names.length} targets · ${state.clips.length} clips${prov?.mesh?.origin ? " · " + prov.mesh.origin : ""}`;
  showMessage("");
  state.dirty = true;
}

// The angle a blend of in-betweens stands for (exact for neighbour blends).
function jawAngle(jaw, weights) {
  return jaw.index.reduce((s, idx, i) => s + weights[idx] * jaw.angles[i], 0);
}

// ---------- sliders ----------
const SET_TITLES = { muscles: "Muscles and jaw", facs: "Action Units", expressions: "Expressions", arkit: "ARKit 52", visemes: "Visemes and VRM presets" };

function groupOf(name, record) {
  const set = record?.set;
  if (set === "facs") {
    if (/_L$/.test(name)) return "Action Units, left";
    if (/_R$/.test(name)) return "Action Units, right";
    return "Action Units, both sides";
  }
  if (set) return SET_TITLES[set] || set;
  if (/^JAW_/.test(name)) return SET_TITLES.muscles;
  const prefix = name.includes("_") ? name.slice(0, name.indexOf("_")) : "other";
  return { M: SET_TITLES.muscles, EXPR: SET_TITLES.expressions }[prefix] || (/^AU\d+$/.test(prefix) ? groupOf(name, { set: "facs" }) : prefix);
}

function sliderRow(name, title, min, max, step, onInput) {
  const row = document.createElement("div");
  row.className = "slider";
  row.dataset.name = name;
  row.innerHTML = `<span class="name"></span><input type="range"><span class="val">0.00</span>`;
  row.querySelector(".name").textContent = name;
  row.title = title;
  const input = row.querySelector("input");
  Object.assign(input, { min, max, step, value: 0 });
  input.setAttribute("aria-label", name);
  input.addEventListener("input", () => onInput(Number(input.value)));
  return { row, input, val: row.querySelector(".val") };
}

function buildSliders(names, records) {
  const groups = new Map();
  const byName = new Map(records.map((r) => [r.name, r]));
  names.forEach((name, i) => {
    const g = groupOf(name, byName.get(name));
    if (!groups.has(g)) groups.set(g, []);
    groups.get(g).push(i);
  });
  const container = $("groups");
  container.replaceChildren();
  state.sliders = new Array(names.length);
  state.jawSlider = null;
  for (const [title, indices] of groups) {
    const details = document.createElement("details");
    details.open = true;
    details.dataset.title = title;
    details.innerHTML = `<summary></summary>`;
    details.querySelector("summary").textContent = `${title} (${indices.length})`;
    for (const i of indices) {
      const name = names[i];
      const driven = state.jaw && state.jaw.index.includes(i);
      if (driven && !state.jawSlider) {
        const j = sliderRow("jaw", `jaw angle, degrees (0 to ${state.jaw.max.toFixed(1)}); drives the in-betweens below as the clips do`, 0, state.jaw.max, 0.05, (deg) => { stopClipDriving(); setJaw(deg); });
        j.row.classList.add("jaw");
        j.row.dataset.name = "jaw";
        state.jawSlider = j;
        details.append(j.row);
      }
      const pose = byName.get(name)?.pose;
      const what = pose ? Object.entries(pose.contraction || {}).map(([m, k]) => `${m} ${k}`).join(", ") + (pose.jaw_deg ? ` jaw ${pose.jaw_deg}°` : "") : "";
      const s = sliderRow(name, driven ? `${name}: driven by the jaw slider` : `${name}${what ? ": " + what : ""}`, 0, 1, 0.01, (w) => { stopClipDriving(); setWeight(i, w); });
      if (driven) { s.row.classList.add("driven"); s.input.disabled = true; }
      state.sliders[i] = s;
      details.append(s.row);
    }
    container.append(details);
  }
  applySearch();
}

function setWeight(i, w) {
  state.weights[i] = w;
  state.dirty = true;
  syncSliders();
}

function setJaw(deg) {
  if (!state.jaw) return;
  state.jawDeg = Math.max(0, Math.min(deg, state.jaw.max));
  jawWeights(state.jaw, state.jawDeg).forEach((w, k) => { state.weights[state.jaw.index[k]] = w; });
  state.dirty = true;
  syncSliders();
}

function syncSliders() {
  state.sliders.forEach((s, i) => {
    const w = state.weights[i];
    if (document.activeElement !== s.input) s.input.value = w;
    s.val.textContent = w.toFixed(2);
    s.row.classList.toggle("active", Math.abs(w) > 1e-4);
  });
  if (state.jawSlider) {
    const deg = jawAngle(state.jaw, state.weights);
    state.jawDeg = deg;
    if (document.activeElement !== state.jawSlider.input) state.jawSlider.input.value = deg;
    state.jawSlider.val.textContent = `${deg.toFixed(1)}°`;
    state.jawSlider.row.classList.toggle("active", deg > 1e-3);
  }
}

function applySearch() {
  const q = $("search").value.trim().toLowerCase();
  for (const d of document.querySelectorAll("#groups details")) {
    let shown = 0;
    for (const r of d.querySelectorAll(".slider")) {
      const hit = !q || r.dataset.name.toLowerCase().includes(q) || d.dataset.title.toLowerCase().includes(q);
      r.hidden = !hit;
      shown += hit;
    }
    d.hidden = shown === 0;
  }
}
$("search").addEventListener("input", applySearch);
$("reset").addEventListener("click", () => {
  setPlaying(false);
  state.weights.fill(0);
  state.time = 0;
  updateTransport();
  state.dirty = true;
  syncSliders();
});

// ---------- clips ----------
function buildClips(animations, defs) {
  const list = $("cliplist");
  list.replaceChildren();
  state.clips = animations.map((clip, k) => {
    const def = defs[k] || {};
    const extra = def.extras?.facebake?.clip;
    const duration = extra?.duration || clip.duration;
    const track = clip.tracks.find((t) => t.name.endsWith(".morphTargetInfluences"));
    const c = { name: clip.name, clip, duration, interp: track ? track.createInterpolant() : null, info: extra?.info, plot: null };
    const el = document.createElement("div");
    el.className = "clip";
    el.setAttribute("role", "option");
    el.dataset.name = clip.name;
    el.textContent = clip.name;
    el.title = extra?.info ? `${extra.info.kind} ${extra.info.subject}, ${duration.toFixed(2)} s, ${extra.info.time}` : `${duration.toFixed(2)} s`;
    el.addEventListener("click", () => { selectClip(c); setPlaying(true); });
    list.append(el);
    c.el = el;
    return c;
  });
  state.clip = null;
  if (state.clips.length) selectClip(state.clips[0]);
}

function clipWeights(c, t, out) {
  if (!c.interp) return out.fill(0);
  const r = c.interp.evaluate(Math.min(Math.max(t, 0), c.duration));
  for (let i = 0; i < out.length; i++) out[i] = r[i] || 0;
  return out;
}

function selectClip(c) {
  if (!c) return;
  state.clip = c;
  for (const x of state.clips) x.el.classList.toggle("selected", x === c);
  c.el.scrollIntoView({ block: "nearest" });
  state.time = 0;
  $("clipname").textContent = c.info ? `${c.info.kind} · ${c.info.subject} · ${c.info.time}` : "";
  if (!c.plot) c.plot = plotData(c);
  drawPlotBackground(c);
  showClipAt(0);
}

function showClipAt(t) {
  state.time = t;
  clipWeights(state.clip, t, state.weights);
  state.dirty = true;
  syncSliders();
  updateTransport();
  drawPlayhead();
}

// A slider moved by hand while a clip is shown: the pose becomes the user's.
function stopClipDriving() {
  setPlaying(false);
}

function setPlaying(on) {
  state.playing = on && !!state.clip;
  if (state.playing && state.time >= state.clip.duration) state.time = 0;
  if (state.playing) state.clock = [state.time, performance.now()];
  $("play").textContent = state.playing ? "❚❚" : "▶";
}

function updateTransport() {
  const d = state.clip ? state.clip.duration : 0;
  $("scrub").max = d || 1;
  if (document.activeElement !== $("scrub")) $("scrub").value = state.time;
  $("time").textContent = `${state.time.toFixed(2)} / ${d.toFixed(2)} s`;
}

$("play").addEventListener("click", () => setPlaying(!state.playing));
$("scrub").addEventListener("input", () => { setPlaying(false); if (state.clip) showClipAt(Number($("scrub").value)); });
$("loop").addEventListener("change", () => { state.loop = $("loop").checked; });
$("speed").addEventListener("input", () => { state.speed = Number($("speed").value); $("speedval").textContent = `${state.speed.toFixed(2)}×`; });
window.addEventListener("keydown", (e) => {
  if (e.code === "Space" && e.target.tagName !== "INPUT") { e.preventDefault(); setPlaying(!state.playing); }
});

// Samples of every target weight over the clip; the jaw in-betweens are drawn as
// one curve, the jaw angle over its largest.
function plotData(c) {
  const n = state.names.length;
  const w = new Float32Array(n);
  const curves = new Map();
  const jaw = state.jaw;
  for (let s = 0; s <= PLOT_SAMPLES; s++) {
    const t = (c.duration * s) / PLOT_SAMPLES;
    clipWeights(c, t, w);
    for (let i = 0; i < n; i++) {
      if (jaw && jaw.index.includes(i)) continue;
      if (!curves.has(i)) curves.set(i, new Float32Array(PLOT_SAMPLES + 1));
      curves.get(i)[s] = w[i];
    }
    if (jaw) {
      if (!curves.has("jaw")) curves.set("jaw", new Float32Array(PLOT_SAMPLES + 1));
      curves.get("jaw")[s] = jawAngle(jaw, w) / jaw.max;
    }
  }
  const active = [...curves].filter(([, v]) => v.some((x) => Math.abs(x) > 1e-3));
  const top = Math.max(1, ...active.map(([, v]) => Math.max(...v)));
  return { active: active.map(([k, v]) => ({ name: k === "jaw" ? `jaw (/${jaw.max.toFixed(1)}°)` : state.names[k], values: v })), top };
}

const plot = $("plot");
const plotBg = document.createElement("canvas");
function drawPlotBackground(c) {
  const rect = plot.getBoundingClientRect();
  plot.width = plotBg.width = Math.max(200, Math.round(rect.width));
  plot.height = plotBg.height = Math.max(60, Math.round(rect.height));
  const g = plotBg.getContext("2d");
  const W = plotBg.width, H = plotBg.height, pad = 4;
  g.fillStyle = "#15161a";
  g.fillRect(0, 0, W, H);
  g.strokeStyle = "#333";
  g.fillStyle = "#777";
  g.font = "10px sans-serif";
  for (let k = 0; k <= 4; k++) {
    const y = H - pad - ((H - 2 * pad) * k) / 4;
    g.beginPath(); g.moveTo(0, y); g.lineTo(W, y); g.stroke();
  }
  // Time labels at least 48 px apart.
  const step = [0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 60].find((s) => (W * s) / c.duration >= 48) || 60;
  for (let t = 0; t <= c.duration + 1e-9; t += step) {
    const x = (t / c.duration) * W;
    g.fillText(`${+t.toFixed(1)}s`, Math.min(x + 2, W - 24), H - 6);
  }
  g.fillText(`${c.plot.top.toFixed(2)}`, 2, 12);
  const legend = [];
  c.plot.active.forEach((curve, k) => {
    const color = PLOT_COLORS[k % PLOT_COLORS.length];
    g.strokeStyle = color;
    g.lineWidth = 1.5;
    g.beginPath();
    curve.values.forEach((v, s) => {
      const x = (s / PLOT_SAMPLES) * W, y = H - pad - (v / c.plot.top) * (H - 2 * pad);
      if (s) g.lineTo(x, y); else g.moveTo(x, y);
    });
    g.stroke();
    legend.push(`<span style="color:${color}">■</span> ${curve.name}`);
  });
  $("plotlegend").innerHTML = legend.join(" &nbsp;") || "no active weights";
  drawPlayhead();
}

function drawPlayhead() {
  if (!state.clip) return;
  const g = plot.getContext("2d");
  g.drawImage(plotBg, 0, 0);
  const x = (state.time / state.clip.duration) * plot.width;
  g.strokeStyle = "#fff";
  g.lineWidth = 1;
  g.beginPath(); g.moveTo(x, 0); g.lineTo(x, plot.height); g.stroke();
}

// ---------- heat map ----------
function heatColors() {
  let max = 0;
  const dists = state.meshes.map((m) => {
    const morph = m.geometry.morphAttributes.position || [];
    const count = m.geometry.attributes.position.count;
    const d = new Float32Array(count * 3);
    state.weights.forEach((w, i) => {
      if (!w || !morph[i]) return;
      const a = morph[i].array;
      for (let k = 0; k < d.length; k++) d[k] += w * a[k];
    });
    const len = new Float32Array(count);
    for (let v = 0; v < count; v++) {
      len[v] = Math.hypot(d[3 * v], d[3 * v + 1], d[3 * v + 2]);
      max = Math.max(max, len[v]);
    }
    return len;
  });
  const c = new THREE.Color();
  state.meshes.forEach((m, k) => {
    const count = m.geometry.attributes.position.count;
    const base = m.userData.colors;
    const col = new Float32Array(count * 3);
    for (let v = 0; v < count; v++) {
      if (base) c.fromBufferAttribute(base, v).multiply(m.userData.material.color);
      else c.copy(m.userData.material.color);
      c.lerp(HEAT, max > 0 ? dists[k][v] / max : 0);
      c.toArray(col, 3 * v);
    }
    m.geometry.setAttribute("color", new THREE.BufferAttribute(col, 3));
    if (!m.userData.heatMaterial) {
      m.userData.heatMaterial = m.userData.material.clone();
      m.userData.heatMaterial.vertexColors = true;
      m.userData.heatMaterial.color = new THREE.Color(1, 1, 1);
    }
    m.material = m.userData.heatMaterial;
  });
  $("legend").hidden = false;
  $("legend").textContent = `heat: red = ${(max * 1000).toFixed(2)} mm`;
}

function plainColors() {
  for (const m of state.meshes) {
    if (m.userData.colors) m.geometry.setAttribute("color", m.userData.colors);
    else m.geometry.deleteAttribute("color");
    m.material = m.userData.material;
  }
  $("legend").hidden = true;
}

$("heat").addEventListener("change", () => { state.heat = $("heat").checked; if (!state.heat) plainColors(); state.dirty = true; });
$("raking").addEventListener("change", () => { state.raking = $("raking").checked; placeLights(state.frame.center, state.frame.size, state.raking); state.redraw = true; });

// ---------- camera ----------
// Every camera preset frames the whole head: the skin's vertices at rest (at most
// FRAME_POINTS of them, evenly strided) all fall inside the view with FRAME_MARGIN of
// the frame's half-height (half-width) to spare on the tightest side.
const FRAME_POINTS = 60000;
const FRAME_MARGIN = 0.14;
function frameFace() {
  const skin = state.meshes.find((m) => m.userData.group === "skin") || state.root;
  const box = new THREE.Box3().setFromObject(skin);
  const size = box.getSize(new THREE.Vector3());
  box.getCenter(state.frame.center);
  state.frame.size = Math.max(size.x, size.y, size.z);
  const meshes = [];
  skin.traverse((o) => { if (o.isMesh) meshes.push(o); });
  const total = meshes.reduce((n, m) => n + m.geometry.attributes.position.count, 0);
  const stride = Math.max(1, Math.ceil(total / FRAME_POINTS));
  const points = [];
  for (const m of meshes) {
    const pos = m.geometry.attributes.position;
    for (let v = 0; v < pos.count; v += stride) points.push(new THREE.Vector3().fromBufferAttribute(pos, v).applyMatrix4(m.matrixWorld));
  }
  state.frame.points = points;
  camera.near = state.frame.size / 100;
  camera.far = state.frame.size * 50;
  camera.updateProjectionMatrix();
  placeLights(state.frame.center, state.frame.size, state.raking);
}

// The distance from the head's centre along `toCamera` (a unit vector) at which every
// framing point fits the view with the margin: a point at lateral offsets (x, y) and
// depth z towards the camera fits when |x| <= (d - z) tan(h/2) (1 - m), likewise y.
function fitDistance(toCamera) {
  const c = state.frame.center;
  const right = new THREE.Vector3().crossVectors(camera.up, toCamera).normalize();
  const up = new THREE.Vector3().crossVectors(toCamera, right);
  const tanV = Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)) * (1 - FRAME_MARGIN);
  const tanH = tanV * Math.max(camera.aspect, 0.1);
  const q = new THREE.Vector3();
  let d = camera.near * 2;
  for (const p of state.frame.points) {
    q.subVectors(p, c);
    const z = q.dot(toCamera);
    d = Math.max(d, z + Math.abs(q.dot(right)) / tanH, z + Math.abs(q.dot(up)) / tanV);
  }
  return d;
}

const CAMERAS = { front: 0, "three-quarter": 35, profile: 90 };
function setCamera(name) {
  const az = THREE.MathUtils.degToRad(CAMERAS[name] ?? 0);
  const toCamera = new THREE.Vector3(Math.sin(az), 0.04, Math.cos(az)).normalize();
  const c = state.frame.center;
  camera.position.copy(c).addScaledVector(toCamera, fitDistance(toCamera));
  controls.target.copy(c);
  controls.update();
  for (const b of document.querySelectorAll("[data-camera]")) b.classList.toggle("on", b.dataset.camera === name);
  state.redraw = true;
}
for (const b of document.querySelectorAll("[data-camera]")) b.addEventListener("click", () => setCamera(b.dataset.camera));

// ---------- drop / open ----------
const stage = $("stage");
stage.addEventListener("dragover", (e) => { e.preventDefault(); stage.classList.add("drop"); });
stage.addEventListener("dragleave", () => stage.classList.remove("drop"));
stage.addEventListener("drop", (e) => {
  e.preventDefault();
  stage.classList.remove("drop");
  const f = e.dataTransfer.files[0];
  if (f) f.arrayBuffer().then((b) => load(b, f.name));
});
$("open").addEventListener("change", () => {
  const f = $("open").files[0];
  if (f) f.arrayBuffer().then((b) => load(b, f.name));
});

// ---------- loop ----------
function resize() {
  const r = stage.getBoundingClientRect();
  const w = Math.max(1, Math.floor(r.width)), h = Math.max(1, Math.floor(r.height));
  if (canvas.width !== w || canvas.height !== h) {
    renderer.setSize(w, h, false);
    state.redraw = true;
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
}

window.addEventListener("resize", () => { state.redraw = true; });

function render() {
  resize();
  if (state.dirty) {
    state.redraw = true;
    for (const m of state.meshes) {
      const inf = m.morphTargetInfluences;
      if (inf) for (let i = 0; i < inf.length; i++) inf[i] = state.weights[i];
    }
    if (state.heat) heatColors();
    state.dirty = false;
  }
  renderer.render(scene, camera);
  state.redraw = false;
  state.frames++;
}

function tick(now) {
  if (state.playing && state.clip) {
    // Clip time advances by page time since the last playing tick (or the press of play).
    let t = state.time + (Math.max(0, now - state.clock[1]) / 1000) * state.speed;
    if (t >= state.clip.duration) {
      if (state.loop) t %= state.clip.duration;
      else { t = state.clip.duration; setPlaying(false); }
    }
    showClipAt(t);
    state.clock = [t, now];
  }
  if (state.dirty || state.redraw) render();
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);

load(params.get("file") || "model.glb", params.get("file") || "model.glb");
