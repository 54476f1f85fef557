// facebake landmark picking (`facebake view --pick HEAD`): the head as `fit` loads it,
// the landmark set (src/fit/landmarks.rs) with where each one is, the current one
// shown on the built-in head; a click on the skin places the current landmark at the
// nearest vertex of the triangle hit (a landmark in a fold, at the fold's deepest
// vertex near the click). Save posts the points to the server, which
// checks them and writes the landmark file (src/cli/pick.rs); download writes the
// same file through the browser.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { sceneFor } from "./face.js";

const $ = (id) => document.getElementById(id);
const SKIN = new THREE.Color(0xc9a58e);
const PARTS = new THREE.Color(0x8f9bb0);
const PLACED = 0xf5c542;
const CURRENT = 0x3fd8ff;
// A click is a press and release within this many pixels (more is an orbit).
const CLICK_PX = 5;
// Landmarks that lie in a fold no ray reaches (subnasale, where the columella meets
// the lip, deep under the nose): a click near one places it at the deepest skin
// vertex as seen from the camera, within DEEP_REACH of the head's radius from the
// point hit and DEEP_STRIP of it across the screen's vertical through that point.
const DEEPEST = new Set(["subnasale"]);
const DEEP_REACH = 0.08;
const DEEP_STRIP = 0.02;

const state = {
  info: null, // /pick/state.json
  set: [], // [{ name, region, where, reference }]
  points: new Map(), // name -> vertex
  current: 0, // index into set
  undo: [], // [{ before: Map, after: Map }]
  redo: [],
  head: null, // { positions, index, skinTriangles, mesh, center, radius }
  ref: null, // the built-in head, same shape
  markers: new Map(), // name -> THREE.Mesh
  redraw: true,
  dirty: false, // changed since the last save
  saved: null, // the last save's answer
  frames: 0,
};

// ---------- the main view ----------
const canvas = $("view");
const { renderer, scene, camera } = sceneFor(canvas, { fov: 30, far: 100, background: 0x3a3e46 });
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = false;
controls.zoomToCursor = true;
controls.addEventListener("change", () => { state.redraw = true; });
const headLight = new THREE.DirectionalLight(0xffffff, 2.2);
scene.add(new THREE.HemisphereLight(0xe8eeff, 0x403830, 0.9), headLight, headLight.target);

// ---------- the reference view (built-in head) ----------
const refCanvas = $("reference");
const { renderer: refRenderer, scene: refScene, camera: refCamera } = sceneFor(refCanvas, {
  fov: 30, far: 100, background: 0x2e323a, aspect: refCanvas.width / refCanvas.height, keep: false,
});
const refLight = new THREE.DirectionalLight(0xffffff, 2.2);
refScene.add(new THREE.HemisphereLight(0xe8eeff, 0x403830, 0.9), refLight, refLight.target);
const refMarker = new THREE.Mesh(new THREE.SphereGeometry(1, 16, 12), new THREE.MeshBasicMaterial({ color: CURRENT }));
refScene.add(refMarker);

// What the test reads (tools/pick_check.mjs) and a console user can drive.
const api = {
  ready: false,
  error: null,
  get points() { return Object.fromEntries(state.points); },
  get current() { return state.set[state.current]?.name; },
  get saved() { return state.saved; },
  get frames() { return state.frames; },
  get vertexCount() { return state.head ? state.head.positions.length / 3 : 0; },
  select: (name) => select(state.set.findIndex((l) => l.name === name)),
  view: (axis) => setView(axis),
  // The camera `distance` (head radii) from `target` along `dir`, looking at it: as
  // a person orbits and zooms to a point.
  look(dir, target, distance) {
    const t = new THREE.Vector3(...target);
    camera.position.copy(t).addScaledVector(new THREE.Vector3(...dir).normalize(), distance * state.head.radius);
    controls.target.copy(t);
    controls.update();
    state.redraw = true;
  },
  // The main camera's projection × view (the head is drawn untransformed, so this
  // takes mesh coordinates to clip space), column-major.
  worldToClip() {
    camera.updateMatrixWorld();
    return new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).toArray();
  },
  canvasRect() { const r = canvas.getBoundingClientRect(); return { left: r.left, top: r.top, width: r.width, height: r.height }; },
  // What a click at (clientX, clientY) would place, without placing it.
  probe: (x, y) => hit(x, y),
};
window.facebakePick = api;

// ---------- meshes ----------
// /pick/*.bin (src/cli/pick.rs mesh_bin): "FBPK", u32 vertices, triangles, skin
// triangles; f32 xyz per vertex; u32 corners per triangle, the skin's first.
async function fetchMesh(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: ${r.status}`);
  const buf = await r.arrayBuffer();
  const head = new DataView(buf);
  if (new TextDecoder().decode(new Uint8Array(buf, 0, 4)) !== "FBPK") throw new Error(`${url}: not a facebake mesh`);
  const nv = head.getUint32(4, true), nt = head.getUint32(8, true), ns = head.getUint32(12, true);
  const positions = new Float32Array(buf, 16, nv * 3);
  const index = new Uint32Array(buf, 16 + 12 * nv, nt * 3);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  geometry.setIndex(new THREE.BufferAttribute(index, 1));
  geometry.addGroup(0, ns * 3, 0);
  geometry.addGroup(ns * 3, (nt - ns) * 3, 1);
  geometry.computeVertexNormals();
  const materials = [
    new THREE.MeshStandardMaterial({ color: SKIN, roughness: 0.75, side: THREE.DoubleSide }),
    new THREE.MeshStandardMaterial({ color: PARTS, roughness: 0.5, side: THREE.DoubleSide }),
  ];
  const mesh = new THREE.Mesh(geometry, materials);
  // The frame: the skin's bounding sphere.
  const skinBox = new THREE.Box3();
  const p = new THREE.Vector3();
  for (let t = 0; t < ns * 3; t++) skinBox.expandByPoint(p.fromArray(positions, 3 * index[t]));
  if (skinBox.isEmpty()) geometry.computeBoundingBox(), skinBox.copy(geometry.boundingBox);
  const center = skinBox.getCenter(new THREE.Vector3());
  const radius = Math.max(1e-9, skinBox.getSize(new THREE.Vector3()).length() / 2);
  // +1 when the triangles wind counter-clockwise seen from outside (the normals
  // point away from the centre on the whole), else -1.
  const normals = geometry.attributes.normal;
  let out = 0;
  for (let t = 0; t < ns * 3; t++) {
    const v = index[t];
    out += p.fromArray(positions, 3 * v).sub(center).dot(new THREE.Vector3().fromBufferAttribute(normals, v));
  }
  return { positions, index, skinTriangles: ns, mesh, center, radius, outward: out < 0 ? -1 : 1 };
}

const vertex = (m, v) => new THREE.Vector3().fromArray(m.positions, 3 * v);

// ---------- camera ----------
const VIEWS = { "+z": [0, 0.03, 1], "-z": [0, 0.03, -1], "+x": [1, 0.03, 0], "-x": [-1, 0.03, 0], "+y": [0, 1, 0.08], "-y": [0, -1, 0.08] };
function setView(axis) {
  const h = state.head;
  const dir = new THREE.Vector3(...(VIEWS[axis] || VIEWS["+z"])).normalize();
  const fit = h.radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.02;
  const d = fit / Math.min(1, camera.aspect);
  camera.position.copy(h.center).addScaledVector(dir, d);
  controls.target.copy(h.center);
  controls.update();
  for (const b of document.querySelectorAll("[data-view]")) b.classList.toggle("on", b.dataset.view === axis);
  state.redraw = true;
}
for (const b of document.querySelectorAll("[data-view]")) b.addEventListener("click", () => setView(b.dataset.view));

// ---------- picking ----------
const raycaster = new THREE.Raycaster();
// The vertex a click at client (x, y) places: the nearest corner of the first
// triangle the ray meets (for a landmark in a fold, the fold's deepest vertex near
// it: `deep` is how far behind the point hit, mesh units); null off the head,
// { part: true } on a part that is not skin.
function hit(x, y) {
  const r = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const first = raycaster.intersectObject(state.head.mesh, false)[0];
  if (!first) return null;
  if (first.faceIndex >= state.head.skinTriangles) return { part: true };
  const corners = [first.face.a, first.face.b, first.face.c];
  const d = corners.map((v) => vertex(state.head, v).distanceToSquared(first.point));
  const nearest = corners[d.indexOf(Math.min(...d))];
  if (!DEEPEST.has(state.set[state.current]?.name)) return { vertex: nearest };
  const deep = deepest(first.point, raycaster.ray.direction);
  return deep ?? { vertex: nearest };
}

// The skin vertex farthest along the view direction `view` within DEEP_REACH of the
// head's radius from `at` and DEEP_STRIP of it across the screen's vertical through
// `at`, with how far behind `at` it is; null when none lies behind it.
function deepest(at, view) {
  const h = state.head;
  const across = new THREE.Vector3(1, 0, 0).applyQuaternion(camera.quaternion);
  const reach = DEEP_REACH * h.radius, strip = DEEP_STRIP * h.radius;
  const p = new THREE.Vector3(), off = new THREE.Vector3();
  let best = null, depth = 0;
  for (let k = 0; k < 3 * h.skinTriangles; k++) {
    const v = h.index[k];
    p.fromArray(h.positions, 3 * v);
    off.subVectors(p, at);
    const behind = off.dot(view);
    if (behind > depth && off.length() < reach && Math.abs(off.dot(across)) < strip) [best, depth] = [v, behind];
  }
  return best === null ? null : { vertex: best, deep: depth };
}

let press = null;
canvas.addEventListener("pointerdown", (e) => { press = e.button === 0 ? { x: e.clientX, y: e.clientY } : null; });
canvas.addEventListener("pointerup", (e) => {
  if (!press || e.button !== 0 || Math.hypot(e.clientX - press.x, e.clientY - press.y) > CLICK_PX) return;
  press = null;
  const h = hit(e.clientX, e.clientY);
  if (!h) return;
  if (h.part) return message(`That is not the skin${state.info.skin ? ` (${state.info.skin})` : ""}: landmarks go on the skin.`);
  const name = state.set[state.current].name;
  change(new Map(state.points).set(name, h.vertex));
  message(h.deep ? `${name}: placed at the deepest point of the fold, ${(h.deep * 1000 * state.info.unit_m).toFixed(1)} mm behind the point clicked.` : "");
  const next = nextUnset(state.current);
  if (next !== null) select(next);
});

// ---------- edits ----------
function change(after, record = true) {
  if (record) { state.undo.push({ before: new Map(state.points), after }); state.redo = []; }
  state.points = new Map(after);
  state.dirty = true;
  refresh();
}
function undo() { const e = state.undo.pop(); if (e) { state.redo.push(e); change(e.before, false); } }
function redo() { const e = state.redo.pop(); if (e) { state.undo.push(e); change(e.after, false); } }
function clearCurrent() {
  const name = state.set[state.current].name;
  if (state.points.has(name)) { const m = new Map(state.points); m.delete(name); change(m); }
}
function nextUnset(from) {
  for (let k = 1; k <= state.set.length; k++) {
    const i = (from + k) % state.set.length;
    if (!state.points.has(state.set[i].name)) return i;
  }
  return null;
}
function select(i) {
  if (i < 0 || i >= state.set.length) return;
  state.current = i;
  refresh();
  $("list").children[i]?.scrollIntoView({ block: "nearest" });
}

// ---------- the page ----------
function message(text) { $("message").hidden = !text; $("message").textContent = text; }

function buildList() {
  const list = $("list");
  list.replaceChildren();
  state.set.forEach((l, i) => {
    const li = document.createElement("li");
    li.dataset.name = l.name;
    li.title = l.where;
    li.innerHTML = `<span class="dot"></span><span><span class="lname"></span><span class="region"></span></span><span class="vertex"></span>`;
    li.querySelector(".lname").textContent = l.name;
    li.querySelector(".region").textContent = l.region;
    li.addEventListener("click", () => select(i));
    list.append(li);
  });
}

function refresh() {
  const l = state.set[state.current];
  $("name").textContent = l.name;
  $("hintname").textContent = l.name;
  $("where").textContent = l.where;
  $("mirror").hidden = !/_[LR]$/.test(l.name);
  for (const li of $("list").children) {
    const v = state.points.get(li.dataset.name);
    li.classList.toggle("set", v !== undefined);
    li.classList.toggle("current", li.dataset.name === l.name);
    li.querySelector(".vertex").textContent = v === undefined ? "" : `v ${v}`;
  }
  const n = state.points.size, min = state.info.min_points;
  $("count").textContent = `${n} of ${state.set.length} placed` + (n < min ? `: fit needs at least ${min}` : "") + (state.dirty ? " · not saved" : "");
  $("undo").disabled = !state.undo.length;
  $("redo").disabled = !state.redo.length;
  placeMarkers();
  placeReference();
  state.redraw = true;
}

function placeMarkers() {
  const h = state.head;
  const size = h.radius * 0.012;
  const current = state.set[state.current].name;
  for (const [name, m] of state.markers) if (!state.points.has(name)) { scene.remove(m); state.markers.delete(name); }
  for (const [name, v] of state.points) {
    let m = state.markers.get(name);
    if (!m) {
      m = new THREE.Mesh(new THREE.SphereGeometry(1, 14, 10), new THREE.MeshBasicMaterial({ color: PLACED }));
      scene.add(m);
      state.markers.set(name, m);
    }
    m.position.copy(vertex(h, v));
    m.scale.setScalar(name === current ? size * 1.5 : size);
    m.material.color.set(name === current ? CURRENT : PLACED);
  }
}

// The built-in head seen from outside the current landmark, with it marked.
function placeReference() {
  const r = state.ref;
  const l = state.set[state.current];
  const p = vertex(r, l.reference);
  refMarker.position.copy(p);
  refMarker.scale.setScalar(r.radius * 0.025);
  const out = new THREE.Vector3().subVectors(p, r.center);
  out.y *= 0.25;
  if (out.z < 0 && Math.abs(out.x) < 0.3 * r.radius) out.z = Math.abs(out.z); // under the chin: from the front
  out.normalize();
  const look = new THREE.Vector3().lerpVectors(r.center, p, 0.55);
  refCamera.position.copy(look).addScaledVector(out, r.radius * 2.6);
  refCamera.lookAt(look);
  refLight.position.copy(refCamera.position);
  refLight.target.position.copy(look);
  refRenderer.render(refScene, refCamera);
}

// Names beside the markers.
function placeLabels() {
  const box = $("labels3d");
  const show = $("labels").checked;
  box.hidden = !show;
  if (!show) return;
  const r = canvas.getBoundingClientRect();
  const current = state.set[state.current].name;
  const seen = new Set();
  for (const [name, m] of state.markers) {
    seen.add(name);
    let el = box.querySelector(`[data-name="${name}"]`);
    if (!el) { el = document.createElement("div"); el.className = "label3d"; el.dataset.name = name; el.textContent = name; box.append(el); }
    // A name shows while its vertex faces the camera (its marker is depth-tested).
    const v = state.points.get(name);
    const normal = new THREE.Vector3().fromBufferAttribute(state.head.mesh.geometry.attributes.normal, v);
    const facing = state.head.outward * normal.dot(new THREE.Vector3().subVectors(camera.position, m.position)) > 0;
    const q = m.position.clone().project(camera);
    el.hidden = !facing || q.z > 1 || q.z < -1;
    el.style.left = `${((q.x + 1) / 2) * r.width}px`;
    el.style.top = `${((1 - q.y) / 2) * r.height}px`;
    el.classList.toggle("current", name === current);
  }
  for (const el of [...box.children]) if (!seen.has(el.dataset.name)) el.remove();
}

// ---------- save, download, open ----------
function body() {
  return JSON.stringify({ points: state.set.filter((l) => state.points.has(l.name)).map((l) => [l.name, state.points.get(l.name)]) });
}
async function save() {
  if (!state.points.size) return message("Nothing to save: place a landmark first.");
  const r = await fetch("pick/save", { method: "POST", headers: { "Content-Type": "application/json", "X-Facebake-Token": state.info.token }, body: body() });
  const text = await r.text();
  if (!r.ok) { state.saved = { error: text }; return message(`Not saved (${r.status}): ${text}`); }
  state.saved = JSON.parse(text);
  state.dirty = false;
  $("saved").textContent = `saved ${state.saved.points} landmarks to ${state.saved.saved}`;
  message("");
  refresh();
}
// The landmark file as the server writes it (src/cli/pick.rs landmark_text), less its comments.
function landmarkText() {
  let s = `# Landmarks on ${state.info.head}, picked with \`facebake view --pick\` (docs/FIT.md).\nformat = "facebake-landmarks-1"\n\n[points]\n`;
  for (const l of state.set) if (state.points.has(l.name)) s += `${l.name} = ${state.points.get(l.name)}\n`;
  const parts = Object.entries(state.info.parts || {});
  if (parts.length) s += `\n[parts]\n` + parts.map(([k, v]) => `${k} = ${JSON.stringify(v)}\n`).join("");
  return s;
}
function download() {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([landmarkText()], { type: "text/plain" }));
  a.download = state.info.output.split(/[\\/]/).pop() || "head.lm.toml";
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
// A landmark file's [points] that are vertex indices of this head (positions and
// unknown names are named and left out).
function openText(text) {
  const m = new Map();
  const skipped = [];
  let section = "";
  for (const raw of text.split(/\r?\n/)) {
    const line = raw.replace(/#.*/, "").trim();
    const sec = /^\[(\w+)\]$/.exec(line);
    if (sec) { section = sec[1]; continue; }
    const kv = /^([A-Za-z_]+)\s*=\s*(.+)$/.exec(line);
    if (!kv || section !== "points") continue;
    const [, name, value] = kv;
    const v = Number(value);
    if (!state.set.some((l) => l.name === name) || !Number.isInteger(v) || v < 0 || v >= api.vertexCount) skipped.push(name);
    else m.set(name, v);
  }
  change(m);
  message(skipped.length ? `Opened ${m.size} landmarks; left out (not a vertex of this head or not of the set): ${skipped.join(", ")}` : `Opened ${m.size} landmarks.`);
}

$("prev").addEventListener("click", () => select((state.current + state.set.length - 1) % state.set.length));
$("next").addEventListener("click", () => select((state.current + 1) % state.set.length));
$("clear").addEventListener("click", clearCurrent);
$("clearall").addEventListener("click", () => change(new Map()));
$("undo").addEventListener("click", undo);
$("redo").addEventListener("click", redo);
$("save").addEventListener("click", save);
$("download").addEventListener("click", download);
$("labels").addEventListener("change", () => { state.redraw = true; });
$("open").addEventListener("change", () => { const f = $("open").files[0]; if (f) f.text().then(openText); });
window.addEventListener("keydown", (e) => {
  if (e.target.tagName === "INPUT") return;
  const k = e.key.toLowerCase();
  if ((e.ctrlKey || e.metaKey) && k === "z") { e.preventDefault(); e.shiftKey ? redo() : undo(); }
  else if ((e.ctrlKey || e.metaKey) && k === "y") { e.preventDefault(); redo(); }
  else if ((e.ctrlKey || e.metaKey) && k === "s") { e.preventDefault(); save(); }
  else if (e.key === "ArrowDown" || k === "n") { e.preventDefault(); $("next").click(); }
  else if (e.key === "ArrowUp" || k === "p") { e.preventDefault(); $("prev").click(); }
  else if (e.key === "Delete" || e.key === "Backspace") clearCurrent();
});
window.addEventListener("beforeunload", (e) => { if (state.dirty) e.preventDefault(); });

// ---------- loop ----------
const stage = $("stage");
const labels = document.createElement("div");
labels.id = "labels3d";
stage.append(labels);
function resize() {
  const r = stage.getBoundingClientRect();
  const w = Math.max(1, Math.floor(r.width)), h = Math.max(1, Math.floor(r.height));
  if (canvas.width !== w || canvas.height !== h) {
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    state.redraw = true;
  }
}
window.addEventListener("resize", () => { state.redraw = true; });
function tick() {
  if (state.head) {
    resize();
    if (state.redraw) {
      headLight.position.copy(camera.position);
      headLight.target.position.copy(controls.target);
      renderer.render(scene, camera);
      placeLabels();
      state.redraw = false;
      state.frames++;
    }
  }
  requestAnimationFrame(tick);
}

async function start() {
  try {
    const info = await (await fetch("pick/state.json")).json();
    state.info = info;
    state.set = info.set;
    state.points = new Map(Object.entries(info.points));
    [state.head, state.ref] = await Promise.all([fetchMesh("pick/mesh.bin"), fetchMesh("pick/reference.bin")]);
    scene.add(state.head.mesh);
    refScene.add(state.ref.mesh);
    const near = state.head.radius / 200, far = state.head.radius * 60;
    Object.assign(camera, { near, far });
    Object.assign(refCamera, { near: state.ref.radius / 200, far: state.ref.radius * 60 });
    refCamera.updateProjectionMatrix();
    controls.minDistance = state.head.radius * 0.05;
    controls.maxDistance = state.head.radius * 20;
    $("file").textContent = `${info.head} (${api.vertexCount} vertices; skin: ${info.skin ?? "all"}) → ${info.output}`;
    buildList();
    resize();
    setView("+z");
    const first = nextUnset(state.set.length - 1);
    select(first ?? 0);
    if (info.notes.length) message(info.notes.join("; "));
    api.ready = true;
  } catch (e) {
    api.error = String(e);
    message(`Could not load the head: ${e}`);
  }
  requestAnimationFrame(tick);
}
start();
