// Browser test of the landmark picking page: serves the built-in head, exported as a
// plain OBJ (assets/head.obj, so each landmark's vertex is known from
// src/fit/landmarks.rs and assets/head.json's hm08 table), with
// `facebake view --pick`, and drives headless Chromium through playwright-core:
//  - the page lists the set with a description each, the current one highlighted,
//    and shows it on the built-in head;
//  - for each landmark the camera takes the axis view that faces the vertex (by the
//    OBJ's own normals) and the mouse clicks where the OBJ's vertex projects
//    (through the page's camera): the landmark lands on that vertex, the subnasale
//    in the fold under the nose (which no ray reaches) too;
//  - a click on an eyeball places nothing; undo, redo and clear do what they say;
//  - save writes the file through the server, download gives the same points, and
//    that file opened in the cleared page and saved again is the same;
//    `facebake fit` takes it and its landmark errors are small;
//  - started again, the page starts from the saved file.
//   node tools/pick_check.mjs BIN OUT_DIR
import { spawn, spawnSync } from "node:child_process";
import { mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const [bin, outDir] = process.argv.slice(2);
if (!outDir) {
  console.error("usage: node tools/pick_check.mjs BIN OUT_DIR");
  process.exit(2);
}
const root = resolve(dirname(fileURLToPath(import.meta.url)), "..");
const head = join(root, "assets/head.obj");
mkdirSync(outDir, { recursive: true });
const lmPath = join(outDir, "head.lm.toml");
rmSync(lmPath, { force: true });
let failures = 0;
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures++;
}

// ---------- what is known without the page ----------
// The set: name → hm08 vertex, from the source that defines it.
const set = [...readFileSync(join(root, "src/fit/landmarks.rs"), "utf8").matchAll(/lm\("(\w+)", (\d+), "\w+"\)/g)].map((m) => ({ name: m[1], hm08: Number(m[2]) }));
const meta = JSON.parse(readFileSync(join(root, "assets/head.json"), "utf8"));
for (const l of set) l.vertex = meta.hm08_index.indexOf(l.hm08);
// The OBJ's vertices and area-weighted normals.
const obj = readFileSync(head, "utf8");
const V = [];
const N = [];
for (const line of obj.split("\n")) {
  if (line.startsWith("v ")) { V.push(line.split(/\s+/).slice(1, 4).map(Number)); N.push([0, 0, 0]); }
}
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
for (const line of obj.split("\n")) {
  if (!line.startsWith("f ")) continue;
  const c = line.split(/\s+/).slice(1).filter(Boolean).map((t) => Number(t.split("/")[0]) - 1);
  for (let i = 1; i + 1 < c.length; i++) {
    const n = cross(sub(V[c[i]], V[c[0]]), sub(V[c[i + 1]], V[c[0]]));
    for (const v of [c[0], c[i], c[i + 1]]) for (let k = 0; k < 3; k++) N[v][k] += n[k];
  }
}
// Winding aside: each normal turned to point away from the head's centre.
const centre = [0, 1, 2].map((k) => V.reduce((s, v) => s + v[k], 0) / V.length);
N.forEach((n, v) => { const d = sub(V[v], centre); if (n[0] * d[0] + n[1] * d[1] + n[2] * d[2] < 0) for (let k = 0; k < 3; k++) n[k] = -n[k]; });
// The triangles, for a ray cast: from which direction is vertex v what a ray towards
// it meets first, and on which of its triangles? Directions on a Fibonacci sphere,
// those nearest its normal first.
const T = [];
for (const line of obj.split("\n")) {
  if (!line.startsWith("f ")) continue;
  const c = line.split(/\s+/).slice(1).filter(Boolean).map((t) => Number(t.split("/")[0]) - 1);
  for (let i = 1; i + 1 < c.length; i++) T.push([c[0], c[i], c[i + 1]]);
}
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
function firstHit(o, dir) {
  let best = null;
  for (const t of T) {
    const [a, b, c] = t.map((v) => V[v]);
    const e1 = sub(b, a), e2 = sub(c, a), h = cross(dir, e2), det = dot(e1, h);
    if (Math.abs(det) < 1e-14) continue;
    const s = sub(o, a), u = dot(s, h) / det;
    if (u < 0 || u > 1) continue;
    const q = cross(s, e1), w = dot(dir, q) / det;
    if (w < 0 || u + w > 1) continue;
    const dist = dot(e2, q) / det;
    if (dist > 0 && (!best || dist < best.dist)) best = { dist, t };
  }
  return best;
}
function visibleFrom(v) {
  const n = N[v], len = Math.hypot(...n), unit = n.map((c) => c / len);
  const dirs = [];
  for (let i = 0; i < 600; i++) {
    const y = 1 - (2 * (i + 0.5)) / 600, r = Math.sqrt(1 - y * y), phi = i * Math.PI * (3 - Math.sqrt(5));
    dirs.push([r * Math.cos(phi), y, r * Math.sin(phi)]);
  }
  dirs.sort((a, b) => dot(b, unit) - dot(a, unit));
  for (const d of [unit, ...dirs]) {
    for (const t of T.filter((t) => t.includes(v))) {
      const hit = firstHit(aimAt(v, t).map((c, k) => c + d[k] * 3), d.map((c) => -c));
      if (hit && hit.t.includes(v)) return { d, t: hit.t };
    }
  }
  return null;
}
// A point a little inside triangle t from its corner v (5 % of the way to its
// centre): a click there meets t, whose nearest corner is v, where a click through
// the vertex itself can slip between the triangles.
const aimAt = (v, t) => V[v].map((c, k) => 0.95 * c + (0.05 / 3) * (V[t[0]][k] + V[t[1]][k] + V[t[2]][k]));
const AXES = { "+z": [0, 0, 1], "+x": [1, 0, 0], "-x": [-1, 0, 0], "-y": [0, -1, 0], "+y": [0, 1, 0], "-z": [0, 0, -1] };

function startServer(extra = []) {
  const server = spawn(bin, ["view", "--pick", head, "--unit", "0.1", "-o", lmPath, "--port", "0", ...extra], { stdio: ["ignore", "pipe", "inherit"] });
  const url = new Promise((res, rej) => {
    let out = "";
    server.stdout.on("data", (d) => {
      out += d;
      const m = /http:\/\/127\.0\.0\.1:\d+\//.exec(out);
      if (m) res(m[0]);
    });
    server.on("exit", (code) => rej(new Error(`facebake view exited with ${code}`)));
  });
  return { server, url };
}

let { server, url } = startServer();
url = await url;
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
}).catch((e) => { server.kill(); throw e; });

// Where vertex v (or a point [x, y, z]) lands on the page, in client pixels, through the page's camera.
async function projected(page, v) {
  const [m, r] = await page.evaluate(() => [window.facebakePick.worldToClip(), window.facebakePick.canvasRect()]);
  const [x, y, z] = Array.isArray(v) ? v : V[v];
  const cx = m[0] * x + m[4] * y + m[8] * z + m[12];
  const cy = m[1] * x + m[5] * y + m[9] * z + m[13];
  const cw = m[3] * x + m[7] * y + m[11] * z + m[15];
  return { x: r.left + ((cx / cw + 1) / 2) * r.width, y: r.top + ((1 - cy / cw) / 2) * r.height };
}
const points = (page) => page.evaluate(() => window.facebakePick.points);

const figures = { exact: 0, views: {}, hidden: {} };
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 }, acceptDownloads: true });
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.facebakePick && (window.facebakePick.ready || window.facebakePick.error), null, { timeout: 60000 });
  figures.load_ms = Date.now() - t0;
  check(!(await page.evaluate(() => window.facebakePick.error)), "the page loaded the head and the built-in head");
  check((await page.evaluate(() => window.facebakePick.vertexCount)) === V.length, `the page's head has the OBJ's ${V.length} vertices`);
  const state = await (await fetch(new URL("pick/state.json", url))).json();
  check(JSON.stringify(state.set.map((l) => l.name)) === JSON.stringify(set.map((l) => l.name)), `the page lists the ${set.length} landmarks of src/fit/landmarks.rs, in order`);
  check(state.set.every((l, i) => l.reference === set[i].vertex), "each landmark's reference on the built-in head is its hm08 vertex");
  const rows = await page.$$eval("#list li", (li) => li.map((e) => ({ name: e.dataset.name, title: e.title })));
  check(rows.length === set.length && rows.every((r) => r.title.length > 20), "every row has its description");
  check((await page.$eval("#list li.current", (e) => e.dataset.name)) === set[0].name && (await page.textContent("#name")) === set[0].name, "the first landmark is current and highlighted");

  // A click on the left eyeball (its frontmost vertex) places nothing.
  const [e0, e1] = meta.groups.eye_L;
  let front = e0;
  for (let v = e0; v < e1; v++) if (V[v][2] > V[front][2]) front = v;
  await page.evaluate(() => window.facebakePick.view("+z"));
  const eye = await projected(page, front);
  await page.mouse.click(eye.x, eye.y);
  check(Object.keys(await points(page)).length === 0 && /not the skin/.test(await page.textContent("#message")), "a click on an eyeball places nothing and says why");

  // A landmark whose vertex no ray from outside reaches (in a fold) is clicked as a
  // person would, where it shows in an axis view: the page takes it to the fold's
  // deepest vertex near the click, which must be the landmark's own.
  const [s0, s1] = meta.groups.skin;
  for (const l of set) {
    if (visibleFrom(l.vertex)) continue;
    const dist = (v) => Math.hypot(...sub(V[v], V[l.vertex]));
    const near = [];
    for (let v = s0; v < s1; v++) if (v !== l.vertex && dist(v) < 0.1) near.push(v);
    near.sort((a, b) => dist(a) - dist(b));
    const seen = near.find((v) => visibleFrom(v));
    figures.hidden[l.name] = { vertex: l.vertex, nearest_reachable: seen, mm: seen === undefined ? null : dist(seen) * 100 };
    console.log(`note ${l.name}: vertex ${l.vertex} is in a fold no ray reaches (the nearest vertex a ray reaches, ${seen}, is ${figures.hidden[l.name].mm?.toFixed(1)} mm from it); clicked where it shows`);
  }
  // Each landmark from the axis view that faces it most, among those that show it.
  for (const l of set) {
    await page.click(`#list li[data-name="${l.name}"]`);
    const ok = (await page.$eval("#list li.current", (e) => e.dataset.name)) === l.name && !(await page.isHidden("#mirror")) === /_[LR]$/.test(l.name);
    if (!ok) check(false, `${l.name}: a click on its row makes it current (with the mirror hint for _L/_R)`);
    const n = N[l.vertex];
    const order = Object.entries(AXES).sort((a, b) => (b[1][0] * n[0] + b[1][1] * n[1] + b[1][2] * n[2]) - (a[1][0] * n[0] + a[1][1] * n[1] + a[1][2] * n[2]));
    let at = null;
    let found = false;
    for (const [axis] of order) {
      await page.evaluate((a) => window.facebakePick.view(a), axis);
      const p = await projected(page, l.vertex);
      const probe = await page.evaluate(([x, y]) => window.facebakePick.probe(x, y), [p.x, p.y]);
      if (probe && probe.vertex === l.vertex) { at = { axis, p }; found = true; break; }
    }
    if (!found && figures.hidden[l.name]) {
      check(false, `${l.name}: no axis view's click where it shows places it on its vertex ${l.vertex}`);
      continue;
    }
    if (!found) {
      // Not shown at that zoom in any axis view: closer in, centred on it, from a
      // direction where (by a ray cast here, on the OBJ) the vertex is what a ray meets first.
      const { d, t } = visibleFrom(l.vertex);
      await page.evaluate(([d, t]) => window.facebakePick.look(d, t, 0.8), [d, V[l.vertex]]);
      at = { axis: `close in from ${d.map((c) => c.toFixed(2)).join(" ")}`, p: await projected(page, aimAt(l.vertex, t)) };
    }
    await page.mouse.click(at.p.x, at.p.y);
    const got = (await points(page))[l.name];
    figures.views[l.name] = { axis: at.axis, vertex: got, expected: l.vertex };
    if (got === l.vertex) figures.exact++;
    else check(false, `${l.name}: placed on vertex ${got}, expected ${l.vertex} (view ${at.axis})`);
  }
  check(figures.exact === set.length, `a click at each landmark's projected vertex places it there: ${figures.exact} of ${set.length}`);

  // Undo, redo, clear.
  const all = await points(page);
  await page.click("#undo");
  const undone = await points(page);
  check(Object.keys(undone).length === set.length - 1 && !(set.at(-1).name in undone), "undo takes the last landmark back");
  await page.keyboard.press("Control+y");
  check(JSON.stringify(await points(page)) === JSON.stringify(all), "redo (Ctrl+Y) puts it again");
  await page.click('#list li[data-name="nose_tip"]');
  await page.click("#clear");
  check(!("nose_tip" in (await points(page))) && !(await page.$eval('#list li[data-name="nose_tip"]', (e) => e.classList.contains("set"))), "clear removes the current landmark");
  await page.keyboard.press("Control+z");
  check(JSON.stringify(await points(page)) === JSON.stringify(all), "undo (Ctrl+Z) brings it back");

  // The picture for the docs.
  await page.click('#list li[data-name="mouth_corner_L"]');
  await page.evaluate(() => window.facebakePick.view("+z"));
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(outDir, "pick.png") });

  // Save through the server; download through the browser.
  await page.click("#save");
  await page.waitForFunction(() => window.facebakePick.saved, null, { timeout: 20000 });
  const saved = await page.evaluate(() => window.facebakePick.saved);
  check(!saved.error && saved.points === set.length, `save: ${JSON.stringify(saved)}`);
  const parse = (text) => {
    const m = {};
    let section = "";
    for (const raw of text.split("\n")) {
      const line = raw.replace(/#.*/, "").trim();
      if (/^\[\w+\]$/.test(line)) section = line;
      const kv = /^(\w+)\s*=\s*(\d+)$/.exec(line);
      if (kv && section === "[points]") m[kv[1]] = Number(kv[2]);
    }
    return m;
  };
  const text = readFileSync(lmPath, "utf8");
  const file = parse(text);
  check(/^format = "facebake-landmarks-1"$/m.test(text) && set.every((l) => file[l.name] === l.vertex), "the saved file holds every landmark's vertex");
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#download")]);
  const downloaded = join(outDir, "downloaded.lm.toml");
  await download.saveAs(downloaded);
  check(JSON.stringify(parse(readFileSync(downloaded, "utf8"))) === JSON.stringify(file), `download (${download.suggestedFilename()}) gives the same points`);
  // Cleared, then the downloaded file opened in the page and saved again: the same file.
  await page.click("#clearall");
  check(Object.keys(await points(page)).length === 0, "clear all removes every landmark");
  await page.setInputFiles("#open", downloaded);
  await page.waitForFunction((n) => Object.keys(window.facebakePick.points).length === n, set.length, { timeout: 10000 });
  await page.click("#save");
  await page.waitForFunction(() => /saved 30/.test(document.getElementById("saved").textContent) && !/not saved/.test(document.getElementById("count").textContent), null, { timeout: 20000 });
  check(JSON.stringify(parse(readFileSync(lmPath, "utf8"))) === JSON.stringify(file), "open LM.toml loads the file into the page; saved again, it is the same");
  check(errors.length === 0, `no page errors${errors.length ? ": " + errors.join("; ") : ""}`);

  // fit takes it.
  const rig = join(outDir, "head.rig.toml");
  const fit = spawnSync(bin, ["fit", head, "--unit", "0.1", "--landmarks", lmPath, "-o", rig], { encoding: "utf8" });
  check(fit.status === 0, `facebake fit takes the saved file${fit.status ? ": " + fit.stderr : ""}`);
  if (fit.status === 0) {
    const report = JSON.parse(readFileSync(join(outDir, "head.fit.json"), "utf8"));
    // On its own vertex (a landmark in a fold too) a landmark is fitted within 1 mm.
    const bound = () => 1;
    const worst = report.landmarks.reduce((w, l) => (l.error_mm / bound(l.name) > w.error_mm / bound(w.name) ? l : w));
    figures.fit = { landmark_rms_mm: report.landmark_rms_mm, landmarks: report.landmarks, surface_rms_mm: report.surface_rms_mm };
    check(report.landmarks.length === set.length && report.landmarks.every((l) => l.error_mm < bound(l.name)) && report.landmark_rms_mm < 1,
      `fit's landmark errors are small: rms ${report.landmark_rms_mm.toFixed(2)} mm (bound 1), worst ${worst.name} ${worst.error_mm.toFixed(2)} mm (bound ${bound(worst.name).toFixed(1)})`);
  }

  // Started again, the page starts from the saved file.
  server.kill();
  ({ server, url } = startServer());
  url = await url;
  await page.goto(url);
  await page.waitForFunction(() => window.facebakePick && window.facebakePick.ready, null, { timeout: 60000 });
  const sorted = (o) => JSON.stringify(Object.entries(o).sort());
  check(sorted(await points(page)) === sorted(file) && (await page.$$("#list li.set")).length === set.length, "started again, the page starts from the saved file");
  writeFileSync(join(outDir, "pick_figures.json"), JSON.stringify(figures, null, 1));
} finally {
  await browser.close();
  server.kill();
}
console.log(failures ? `${failures} picking checks failed` : "picking page: all checks passed");
process.exit(failures ? 1 : 0);
