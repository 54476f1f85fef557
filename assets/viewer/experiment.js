// facebake experiment page: one subject's session of the paper's two subjective
// experiments (section 3) on a baked head (`facebake view --experiment`).
// Experiment 1: per expression, a slider per muscle kind and one for the jaw, all
// from neutral, until the face looks natural; "record" keeps the settings.
// Experiment 2: per transition, the five time patterns played side by side at an
// adjustable duration; the subject ticks the unnatural ones and sets the shortest
// and longest natural duration. The results are one JSON file
// (`facebake-subject-1`, docs/DECIDE.md), saved through the browser: nothing leaves
// the machine and the server keeps no state.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { jawInBetweens, muscleBasis, poseWeights, sceneFor, PATTERNS } from "./face.js";

const $ = (id) => document.getElementById(id);
const canvas = $("view");
const { renderer, scene, camera } = sceneFor(canvas, { fov: 22, far: 20, background: 0x3a3e46 });
const key = new THREE.DirectionalLight(0xfff2e2, 2.4);
scene.add(new THREE.HemisphereLight(0xdde6ff, 0x40362e, 0.6), key, key.target);

const state = { protocol: null, names: [], meshes: [], basis: new Map(), jaw: null, phase: "loading", index: 0, rates: {}, jawDeg: 0, judgement: null, start: performance.now() };
const results = { format: "facebake-subject-1", subject: "S1", date: new Date().toISOString(), protocol: "", rig: "", expressions: [], transitions: [] };

// What the browser test drives (tools/experiment_check.mjs).
const api = {
  ready: false,
  error: null,
  get phase() { return state.phase; },
  get step() { return state.phase === "one" ? state.protocol.expressions[state.index].id : state.phase === "two" ? transitionLabel(state.protocol.transitions[state.index]) : null; },
  setSlider(kind, value) { const s = document.querySelector(`.slider[data-kind="${kind}"] input`); if (!s) throw new Error(`no slider ${kind}`); s.value = value; s.dispatchEvent(new Event("input")); },
  setDuration(s) { $("duration").value = s; $("duration").dispatchEvent(new Event("input")); },
  tick(pattern) { const c = document.querySelector(`#patterns input[data-pattern="${pattern}"]`); c.checked = true; c.dispatchEvent(new Event("change")); },
  click(id) { $(id).click(); },
  results: () => JSON.parse(JSON.stringify(results)),
  frames: 0,
};
window.experiment = api;

function fail(e) {
  api.error = String(e && e.message ? e.message : e);
  $("step").textContent = `error: ${api.error}`;
  api.ready = true;
}

Promise.all([
  fetch("protocol.json").then((r) => { if (!r.ok) throw new Error(`protocol.json: HTTP ${r.status}`); return r.json(); }),
  fetch("model.glb").then((r) => { if (!r.ok) throw new Error(`model.glb: HTTP ${r.status}`); return r.arrayBuffer(); }),
]).then(([protocol, bytes]) => new GLTFLoader().parse(bytes, "", (gltf) => { try { setup(protocol, gltf); } catch (e) { fail(e); } }, fail)).catch(fail);

function setup(protocol, gltf) {
  state.protocol = protocol;
  results.protocol = protocol.name || "";
  results.rig = protocol.rig || "";
  const json = gltf.parser.json;
  const meshDef = json.meshes[0];
  state.names = meshDef.extras?.targetNames || [];
  const records = meshDef.extras?.facebake?.targets || [];
  state.basis = muscleBasis(state.names, records);
  state.jaw = jawInBetweens(state.names, records, json.asset?.extras?.facebake?.jaw_steps);
  const kinds = new Set([...state.basis.values()].map((b) => b.kind));
  const missing = protocol.muscles.map((m) => m.kind).filter((k) => !kinds.has(k));
  if (missing.length) throw new Error(`the file has no muscle targets for ${missing.join(", ")}: bake with --sets muscles`);
  scene.add(gltf.scene);
  gltf.scene.traverse((o) => { if (o.isMesh && o.morphTargetInfluences) state.meshes.push(o); });
  frame(gltf.scene);
  window.addEventListener("resize", resize);
  resize();
  $("subject").addEventListener("input", () => { results.subject = $("subject").value.trim() || "S1"; });
  $("natural").addEventListener("click", recordExpression);
  $("duration").addEventListener("input", () => { $("durval").textContent = `${Number($("duration").value).toFixed(2)} s`; });
  $("setshort").addEventListener("click", () => { state.judgement.shortest_s = Number($("duration").value); $("shortval").textContent = `${state.judgement.shortest_s.toFixed(2)} s`; });
  $("setlong").addEventListener("click", () => { state.judgement.longest_s = Number($("duration").value); $("longval").textContent = `${state.judgement.longest_s.toFixed(2)} s`; });
  $("judged").addEventListener("click", recordTransition);
  $("save").addEventListener("click", save);
  $("duration").min = protocol.durations?.min ?? 0.1;
  $("duration").max = protocol.durations?.max ?? 3;
  begin(protocol.expressions.length ? "one" : "two", 0);
  requestAnimationFrame(draw);
  api.ready = true;
}

// Frames the face: the skin's box, seen from the front with a margin.
function frame(root) {
  const box = new THREE.Box3().setFromObject(root);
  const size = box.getSize(new THREE.Vector3());
  const center = box.getCenter(new THREE.Vector3());
  const head = Math.max(size.y, size.x) * 1.15;
  const dist = head / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)));
  camera.position.set(center.x, center.y, center.z + size.z / 2 + dist);
  camera.lookAt(center);
  camera.near = dist / 20;
  camera.far = dist * 20;
  key.position.set(center.x + dist * 0.5, center.y + dist * 0.7, center.z + dist);
  key.target.position.copy(center);
  state.center = center;
  state.head = head;
}

function resize() {
  const r = canvas.parentElement.getBoundingClientRect();
  renderer.setSize(Math.max(1, r.width), Math.max(1, r.height), false);
}

function begin(phase, index) {
  state.phase = phase;
  state.index = index;
  const p = state.protocol;
  $("one").hidden = phase !== "one";
  $("two").hidden = phase !== "two";
  $("done").hidden = phase !== "done";
  if (phase === "one") {
    const e = p.expressions[index];
    $("step").textContent = "experiment 1: expressions";
    $("progress").textContent = `${index + 1} of ${p.expressions.length}`;
    $("expression").textContent = e.label || e.id;
    state.rates = {};
    state.jawDeg = 0;
    buildSliders();
  } else if (phase === "two") {
    const t = p.transitions[index];
    $("step").textContent = "experiment 2: transitions";
    $("progress").textContent = `${index + 1} of ${p.transitions.length}`;
    $("transition").textContent = transitionLabel(t);
    state.judgement = { from: t.from, to: t.to, unnatural: [], shortest_s: null, longest_s: null };
    $("shortval").textContent = "–";
    $("longval").textContent = "–";
    $("patterns").replaceChildren(...p.patterns.map((name) => {
      const l = document.createElement("label");
      const c = document.createElement("input");
      c.type = "checkbox";
      c.dataset.pattern = name;
      c.addEventListener("change", () => {
        const u = new Set(state.judgement.unnatural);
        if (c.checked) u.add(name); else u.delete(name);
        state.judgement.unnatural = p.patterns.filter((q) => u.has(q));
      });
      l.append(`${name} `, c, " unnatural");
      return l;
    }));
  } else {
    $("step").textContent = "done";
    $("progress").textContent = "";
    $("summary").textContent = JSON.stringify(results, null, 1);
  }
}

function transitionLabel(t) {
  return `${t.from} → ${t.to}`;
}

function buildSliders() {
  const rows = state.protocol.muscles.map((m) => sliderRow(m.kind, m.label || m.kind, m.min, m.max, 0.01, (v) => { state.rates[m.kind] = v; }));
  const j = state.protocol.jaw;
  if (j && state.jaw) rows.push(sliderRow("jaw", "jaw, degrees", j.min, Math.min(j.max, state.jaw.max), 0.1, (v) => { state.jawDeg = v; }));
  $("sliders").replaceChildren(...rows);
}

function sliderRow(kind, label, min, max, step, set) {
  const row = document.createElement("div");
  row.className = "slider";
  row.dataset.kind = kind;
  const input = Object.assign(document.createElement("input"), { type: "range", min, max, step, value: 0 });
  const val = document.createElement("span");
  val.textContent = "0.00";
  input.addEventListener("input", () => { const v = Number(input.value); set(v); val.textContent = v.toFixed(2); });
  const name = document.createElement("span");
  name.textContent = label;
  row.append(name, input, val);
  return row;
}

function recordExpression() {
  const e = state.protocol.expressions[state.index];
  const rates = {};
  for (const m of state.protocol.muscles) rates[m.kind] = state.rates[m.kind] || 0;
  if (state.protocol.jaw && state.jaw) rates.jaw = state.jawDeg;
  results.expressions.push({ id: e.id, rates });
  next();
}

function recordTransition() {
  const j = state.judgement;
  const d = Number($("duration").value);
  results.transitions.push({ from: j.from, to: j.to, unnatural: j.unnatural, shortest_s: j.shortest_s ?? d, longest_s: Math.max(j.longest_s ?? d, j.shortest_s ?? d) });
  next();
}

function next() {
  const p = state.protocol;
  if (state.phase === "one" && state.index + 1 < p.expressions.length) begin("one", state.index + 1);
  else if (state.phase === "one" && p.transitions.length) begin("two", 0);
  else if (state.phase === "two" && state.index + 1 < p.transitions.length) begin("two", state.index + 1);
  else begin("done", 0);
}

function save() {
  const blob = new Blob([JSON.stringify(results, null, 2)], { type: "application/json" });
  const a = Object.assign(document.createElement("a"), { href: URL.createObjectURL(blob), download: `${results.subject}.json` });
  document.body.append(a);
  a.click();
  a.remove();
}

function apply(weights) {
  for (const m of state.meshes) {
    const inf = m.morphTargetInfluences;
    for (let i = 0; i < inf.length; i++) inf[i] = weights[i];
  }
}

function expressionRates(id) {
  const e = state.protocol.expressions.find((x) => x.id === id) || state.protocol.poses?.[id];
  return e?.rates || {};
}

function draw(now) {
  const n = state.names.length;
  const { width, height } = renderer.domElement;
  renderer.setScissorTest(false);
  renderer.clear();
  if (state.phase === "one") {
    camera.aspect = width / height;
    camera.updateProjectionMatrix();
    renderer.setViewport(0, 0, width, height);
    apply(poseWeights(n, state.basis, state.jaw, state.rates, state.jawDeg));
    renderer.render(scene, camera);
  } else if (state.phase === "two") {
    // Five heads, one per pattern, on the same clock: the change, then a hold of half a second.
    const t = state.protocol.transitions[state.index];
    const d = Number($("duration").value);
    const cycle = d + 0.5;
    const u = Math.min((((now - state.start) / 1000) % cycle) / d, 1);
    const from = t.from === "neutral" ? {} : expressionRates(t.from);
    const to = t.to === "neutral" ? {} : expressionRates(t.to);
    const patterns = state.protocol.patterns;
    const w = Math.floor(width / patterns.length);
    camera.aspect = w / height;
    camera.updateProjectionMatrix();
    renderer.setScissorTest(true);
    patterns.forEach((name, i) => {
      const f = PATTERNS[name](u);
      const rates = {};
      for (const k of new Set([...Object.keys(from), ...Object.keys(to)])) if (k !== "jaw") rates[k] = (from[k] || 0) + ((to[k] || 0) - (from[k] || 0)) * f;
      const jaw = (from.jaw || 0) + ((to.jaw || 0) - (from.jaw || 0)) * f;
      apply(poseWeights(n, state.basis, state.jaw, rates, jaw));
      renderer.setViewport(i * w, 0, w, height);
      renderer.setScissor(i * w, 0, w, height);
      renderer.render(scene, camera);
    });
  }
  api.frames++;
  requestAnimationFrame(draw);
}
