// Browser test of the viewer page: serves FILE with `facebake view`, drives headless
// Chromium (Debian's `chromium`) through playwright-core, and checks that
//  - every target name (mesh.extras.targetNames, read here from the GLB itself) has a
//    slider, every animation a clip entry, grouped as the file's target sets;
//  - moving a muscle slider changes pixels, and only where the face is and the
//    target moves vertices;
//  - the jaw slider drives the in-betweens piecewise-linearly between their angles
//    (pose.jaw_deg of each JAW_ target's record);
//  - a playing clip changes the picture over time, at the chosen speed;
//  - heat map and camera presets change the picture; a file opened from the page
//    loads; no console errors;
//  - the header names the served file, and every camera preset frames the whole
//    head (its vertices' screen rectangle) with a margin on every side.
// The page is the one inside the binary, or VIEWER_DIR's build when given.
// Screenshots and a JSON of the figures (page load time, frame rate) go to OUT_DIR.
//   node tools/viewer_check.mjs BIN FILE.glb OUT_DIR [VIEWER_DIR]
import { spawn } from "node:child_process";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";

const [bin, glb, outDir, viewerDir] = process.argv.slice(2);
if (!outDir) {
  console.error("usage: node tools/viewer_check.mjs BIN FILE.glb OUT_DIR [VIEWER_DIR]");
  process.exit(2);
}
mkdirSync(outDir, { recursive: true });

function glbJson(path) {
  const b = readFileSync(path);
  if (b.toString("latin1", 0, 4) !== "glTF") throw new Error(`${path}: not a GLB`);
  const len = b.readUInt32LE(12);
  return JSON.parse(b.toString("utf8", 20, 20 + len));
}
const json = glbJson(glb);
const names = json.meshes[0].extras.targetNames;
const records = json.meshes[0].extras.facebake.targets;
const clipNames = (json.animations || []).map((a) => a.name);

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures++;
}

const server = spawn(bin, ["view", glb, "--port", "0", ...(viewerDir ? ["--viewer-dir", viewerDir] : [])], { stdio: ["ignore", "pipe", "inherit"] });
const url = await new Promise((resolve, reject) => {
  let out = "";
  server.stdout.on("data", (d) => {
    out += d;
    const m = /http:\/\/127\.0\.0\.1:\d+\//.exec(out);
    if (m) resolve(m[0]);
  });
  server.on("exit", (code) => reject(new Error(`facebake view exited with ${code}`)));
});
console.log(`server: ${url}`);

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
}).catch((e) => {
  server.kill();
  throw e;
});
const figures = { file: glb, targets: names.length, clips: clipNames.length, viewport: [1200, 800] };
try {
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 } });
  const errors = [];
  const t0 = Date.now();
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("requestfailed", (r) => errors.push(`request failed: ${r.url()} ${r.failure()?.errorText} at ${Date.now() - t0} ms`));

  await page.goto(url);
  await page.waitForFunction(() => window.facebake && window.facebake.ready, null, { timeout: 60000 });
  figures.load_ms_wall = Date.now() - t0;
  figures.load_ms_page = await page.evaluate(() => window.facebake.loadMs);
  check(!(await page.evaluate(() => window.facebake.error)), "page opened the file without error");
  const base = glb.split("/").pop();
  const header = await page.evaluate(() => document.getElementById("file").textContent);
  check(header.startsWith(`${base} · ${names.length} targets`), `the header names the served file: "${header}"`);
  const view = page.locator("#view");
  await view.screenshot({ path: join(outDir, "01_rest.png") });
  await page.screenshot({ path: join(outDir, "00_page.png") });

  // Every target and clip listed.
  const sliderNames = await page.$$eval("#groups .slider", (rows) => rows.map((r) => r.dataset.name));
  const missing = names.filter((n) => !sliderNames.includes(n));
  check(missing.length === 0 && sliderNames.filter((n) => n !== "jaw").length === names.length, `a slider for each of the ${names.length} targets${missing.length ? " (missing " + missing.join(", ") + ")" : ""}`);
  const listed = await page.$$eval("#cliplist .clip", (els) => els.map((e) => e.dataset.name));
  check(JSON.stringify(listed) === JSON.stringify(clipNames), `all ${clipNames.length} clips listed in file order`);

  // Grouped as the file groups them: the set of each target's record.
  const groups = await page.evaluate(() => window.facebake.groups);
  const groupOf = new Map(groups.flatMap((g) => g.targets.map((t) => [t, g.title])));
  const bySet = new Map();
  for (const r of records) {
    if (!bySet.has(r.set)) bySet.set(r.set, new Set());
    bySet.get(r.set).add(groupOf.get(r.name));
  }
  check(bySet.get("muscles")?.size === 1 && bySet.get("expressions")?.size === 1, "muscles (with the jaw) and expressions each in one group");
  const au = records.filter((r) => r.set === "facs");
  check(au.every((r) => groupOf.get(r.name) === (r.name.endsWith("_L") ? "Action Units, left" : r.name.endsWith("_R") ? "Action Units, right" : "Action Units, both sides")), "AUs grouped left / right / both sides");

  // Search narrows the list.
  await page.fill("#search", "zygomaticus");
  const shown = await page.$$eval("#groups .slider", (rows) => rows.filter((r) => !r.hidden && r.offsetParent).map((r) => r.dataset.name));
  check(shown.length > 0 && shown.every((n) => n.includes("zygomaticus")), `search "zygomaticus" shows ${shown.join(", ")}`);
  await page.fill("#search", "");

  // A muscle slider changes pixels where the face is.
  await page.evaluate(() => window.facebake.snapshot("rest"));
  const muscle = names.find((n) => n === "M_zygomaticus_major_L") || names[0];
  await page.locator(`.slider[data-name="${muscle}"] input`).fill("1");
  const w = await page.evaluate(() => window.facebake.weights());
  check(w[names.indexOf(muscle)] === 1 && w.filter((x) => x !== 0).length === 1, `slider ${muscle} sets its weight to 1 and only it`);
  await page.evaluate(() => window.facebake.snapshot("moved"));
  const d = await page.evaluate(() => window.facebake.diff("rest", "moved"));
  const face = await page.evaluate(() => window.facebake.faceRect());
  const moved = await page.evaluate((n) => window.facebake.movedRect(n), muscle);
  const within = (b, r) => b && b[0] >= r[0] && b[1] >= r[1] && b[2] <= r[2] && b[3] <= r[3];
  check(d.changed > 200 && within(d.box, face) && within(d.box, moved), `moving ${muscle}: ${d.changed} pixels changed, box ${JSON.stringify(d.box)} inside the face ${JSON.stringify(face.map(Math.round))} and inside what the target moves ${JSON.stringify(moved.map(Math.round))}`);
  figures.slider_changed_pixels = d.changed;
  await view.screenshot({ path: join(outDir, "02_slider.png") });

  // The jaw slider drives the in-betweens between their recorded angles.
  const jaw = records.filter((r) => /^JAW_/.test(r.name)).sort((a, b) => a.pose.jaw_deg - b.pose.jaw_deg);
  if (jaw.length >= 2) {
    const [a1, a2] = [jaw[0].pose.jaw_deg, jaw[1].pose.jaw_deg];
    const i1 = names.indexOf(jaw[0].name), i2 = names.indexOf(jaw[1].name);
    await page.locator('.slider[data-name="jaw"] input').fill(String((a1 + a2) / 2));
    const wj = await page.evaluate(() => window.facebake.weights());
    check(Math.abs(wj[i1] - 0.5) < 1e-6 && Math.abs(wj[i2] - 0.5) < 1e-6, `jaw at ${(a1 + a2) / 2}°: ${jaw[0].name} = ${wj[i1]}, ${jaw[1].name} = ${wj[i2]} (expected 0.5 each)`);
    await page.locator('.slider[data-name="jaw"] input').fill(String(a1 / 2));
    const wh = await page.evaluate(() => window.facebake.weights());
    check(Math.abs(wh[i1] - 0.5) < 1e-6 && wh[i2] === 0, `jaw at ${a1 / 2}°: ${jaw[0].name} = ${wh[i1]} (expected 0.5)`);
  }

  // Heat map and camera presets change the picture.
  await page.check("#heat");
  await page.evaluate(() => window.facebake.snapshot("heat"));
  const dh = await page.evaluate(() => window.facebake.diff("moved", "heat"));
  check(dh.changed > 200, `heat map recolours ${dh.changed} pixels`);
  await view.screenshot({ path: join(outDir, "03_heat.png") });
  await page.uncheck("#heat");
  // Each preset frames the whole head: its screen rectangle inside the view with at
  // least 4 % of the view's height (width) to spare above and below (left and right).
  figures.head_margin = {};
  for (const cam of ["three-quarter", "profile", "front"]) {
    await page.click(`[data-camera="${cam}"]`);
    await page.evaluate((c) => window.facebake.snapshot(c), cam);
    await view.screenshot({ path: join(outDir, `04_camera_${cam}.png`) });
    const { rect, width, height } = await page.evaluate(() => window.facebake.headRect());
    const margin = { top: rect[1] / height, bottom: (height - rect[3]) / height, left: rect[0] / width, right: (width - rect[2]) / width };
    figures.head_margin[cam] = Object.fromEntries(Object.entries(margin).map(([k, v]) => [k, +v.toFixed(3)]));
    check(Object.values(margin).every((m) => m >= 0.04), `${cam}: the head fits with a margin (top ${margin.top.toFixed(3)}, bottom ${margin.bottom.toFixed(3)}, left ${margin.left.toFixed(3)}, right ${margin.right.toFixed(3)} of the view)`);
  }
  const dc = await page.evaluate(() => window.facebake.diff("front", "profile"));
  check(dc.changed > 1000, `profile differs from front in ${dc.changed} pixels`);

  await page.click("#reset");
  const wr = await page.evaluate(() => window.facebake.weights());
  check(wr.every((x) => x === 0), "reset sets every weight to 0");

  // A clip plays (once, no loop, at a quarter speed so that the slow software
  // renderer gets several frames): time advances and the frames change.
  const clip = clipNames.find((n) => n === "emotion_01_surprise") || clipNames[0];
  await page.uncheck("#loop");
  await page.locator("#speed").fill("0.25");
  await page.click(`#cliplist .clip[data-name="${clip}"]`);
  check(await page.evaluate(() => window.facebake.playing), `clicking ${clip} plays it`);
  const times = [];
  const changes = [];
  for (let k = 0; k < 12 && (k === 0 || (await page.evaluate(() => window.facebake.playing))); k++) {
    times.push(await page.evaluate(() => window.facebake.time));
    await page.evaluate((k) => window.facebake.snapshot(`play${k}`), k);
    if (k) changes.push((await page.evaluate((k) => window.facebake.diff(`play${k - 1}`, `play${k}`), k)).changed);
    if (k === 1) await view.screenshot({ path: join(outDir, "05_playing.png") });
    await page.waitForTimeout(150);
  }
  check(times.length >= 2 && times.every((t, k) => !k || t > times[k - 1]), `clip time advances: ${times.map((t) => t.toFixed(2)).join(", ")} s`);
  check(changes.some((c) => c > 50), `frames change over the clip: ${changes.join(", ")} pixels between snapshots`);
  await page.screenshot({ path: join(outDir, "06_page_playing.png") });

  // Frame rate while a clip plays, and the speed control: clip seconds per page
  // second between two playing ticks.
  const longClip = clipNames.reduce((a, b) => (json.animations[clipNames.indexOf(b)].extras.facebake.clip.duration > json.animations[clipNames.indexOf(a)].extras.facebake.clip.duration ? b : a));
  await page.evaluate((n) => window.facebake.select(n), longClip);
  const rate = async (speed) => {
    await page.locator("#speed").fill(String(speed));
    await page.evaluate(() => window.facebake.play());
    await page.waitForTimeout(500);
    const a = await page.evaluate(() => [window.facebake.clock, window.facebake.frames]);
    await page.waitForTimeout(2500);
    const b = await page.evaluate(() => [window.facebake.clock, window.facebake.frames]);
    return { speed: (b[0][0] - a[0][0]) / ((b[0][1] - a[0][1]) / 1000), fps: ((b[1] - a[1]) * 1000) / (b[0][1] - a[0][1]) };
  };
  const slow = await rate(0.25), fast = await rate(2), real = await rate(1);
  check(Math.abs(slow.speed - 0.25) < 1e-3 && Math.abs(fast.speed - 2) < 1e-3, `speed 0.25× plays ${slow.speed.toFixed(3)} s/s, 2× plays ${fast.speed.toFixed(3)} s/s (${longClip})`);
  figures.fps_playing = +real.fps.toFixed(1);
  await page.evaluate(() => window.facebake.pause());

  // Opening a file from the page (as a drop does): the same targets and clips.
  const loads = await page.evaluate(() => window.facebake.loads);
  await page.setInputFiles("#open", glb);
  await page.waitForFunction((n) => window.facebake.loads > n, loads, { timeout: 60000 });
  check((await page.evaluate(() => document.getElementById("file").textContent)).startsWith(`${base} ·`), `the header names the opened file`);
  const reopened = await page.evaluate(() => [window.facebake.targets.length, window.facebake.clips.length]);
  check(reopened[0] === names.length && reopened[1] === clipNames.length, `opened ${base} from the page: ${reopened[0]} targets, ${reopened[1]} clips`);

  // The README's picture: the page at 1000 × 640, the surprise clip at its apex.
  await page.setViewportSize({ width: 1000, height: 640 });
  await page.evaluate(() => window.facebake.snapshot("resized"));
  await page.evaluate((n) => { window.facebake.camera("front"); window.facebake.select(n); window.facebake.seek(0.45); }, clip);
  await page.evaluate(() => window.facebake.snapshot("readme"));
  await page.screenshot({ path: join(outDir, "viewer_readme.jpg"), type: "jpeg", quality: 82 });
  await page.screenshot({ path: join(outDir, "viewer_readme.png") });

  check(errors.length === 0, `no console errors${errors.length ? ": " + errors.join(" | ") : ""}`);
} finally {
  await browser.close();
  server.kill();
}
writeFileSync(join(outDir, "viewer_figures.json"), JSON.stringify(figures, null, 2) + "\n");
console.log(`figures: ${JSON.stringify(figures)}`);
console.log(`screenshots in ${outDir}`);
process.exit(failures ? 1 : 0);
