// Browser test of the experiment page: serves FILE with `facebake view --experiment`
// (the paper's protocol), drives headless Chromium through playwright-core as a
// scripted subject, and checks that
//  - experiment 1 asks for every expression of the protocol with a slider per muscle
//    kind and the jaw; moving a slider changes the face's pixels;
//  - experiment 2 shows the five patterns side by side: at a mid-transition moment
//    the five heads differ;
//  - the saved results (the page's download) are a subject file holding what the
//    subject set, which `facebake decide` turns into a FACS file that `bake --facs`
//    takes, with the subject's settings as its Table 3 row.
//   node tools/experiment_check.mjs BIN FILE.glb OUT_DIR
import { spawn, spawnSync } from "node:child_process";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";

const [bin, glb, outDir] = process.argv.slice(2);
if (!outDir) {
  console.error("usage: node tools/experiment_check.mjs BIN FILE.glb OUT_DIR");
  process.exit(2);
}
mkdirSync(outDir, { recursive: true });
let failures = 0;
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures++;
}

const server = spawn(bin, ["view", glb, "--experiment", "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
const url = await new Promise((resolve, reject) => {
  let out = "";
  server.stdout.on("data", (d) => {
    out += d;
    const m = /http:\/\/127\.0\.0\.1:\d+\//.exec(out);
    if (m) resolve(m[0]);
  });
  server.on("exit", (code) => reject(new Error(`facebake view exited with ${code}`)));
});
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
}).catch((e) => { server.kill(); throw e; });

// The sum of |difference| of two screenshots' bytes over a region (RGBA from a canvas).
async function pixels(page) {
  return page.evaluate(() => {
    const c = document.getElementById("view");
    const s = document.createElement("canvas");
    s.width = c.width; s.height = c.height;
    const g = s.getContext("2d");
    g.drawImage(c, 0, 0);
    return Array.from(g.getImageData(0, 0, s.width, s.height).data);
  });
}
const differ = (a, b, from = 0, to = a.length) => { let d = 0; for (let i = from; i < to; i++) d += Math.abs(a[i] - b[i]); return d; };

try {
  const page = await browser.newPage({ viewport: { width: 1200, height: 700 }, acceptDownloads: true });
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  await page.goto(url);
  await page.waitForFunction(() => window.experiment && window.experiment.ready, null, { timeout: 60000 });
  check(!(await page.evaluate(() => window.experiment.error)), "page loaded the protocol and the file");
  const protocol = await (await fetch(new URL("protocol.json", url))).json();
  check(protocol.expressions.length === 6 && protocol.transitions.length === 12, "the paper's protocol: 6 expressions, 12 transitions");
  await page.fill("#subject", "scripted");
  // Experiment 1: the subject's setting per expression is Table 3's row scaled by 1.1.
  const settings = {};
  for (const e of protocol.expressions) {
    check((await page.evaluate(() => window.experiment.step)) === e.id, `experiment 1 asks for ${e.id}`);
    const before = await pixels(page);
    const drawn = await page.evaluate(() => window.experiment.frames);
    settings[e.id] = {};
    for (const [kind, k] of Object.entries(e.rates)) {
      const v = Math.round(k * 1.1 * 100) / 100;
      settings[e.id][kind] = v;
      await page.evaluate(([kind, v]) => window.experiment.setSlider(kind, v), [kind, v]);
    }
    // Two frames drawn after the sliders moved, however slow the software renderer is.
    await page.waitForFunction((f) => window.experiment.frames >= f + 2, drawn, { timeout: 60000 });
    const after = await pixels(page);
    check(differ(before, after) > 1000, `${e.id}: the sliders change the face`);
    if (e.id === "happiness") await page.screenshot({ path: join(outDir, "experiment_1.png") });
    await page.evaluate(() => window.experiment.click("natural"));
  }
  // Experiment 2: I and V unnatural for the first transition; bounds 0.3-1.2 s.
  for (let i = 0; i < protocol.transitions.length; i++) {
    const t = protocol.transitions[i];
    if (i === 0) {
      await page.evaluate(() => window.experiment.setDuration(3));
      // Five viewports, I to V: I (u) and II (1 - (1 - u)^2) differ at every moment of
      // the change; the largest difference of the first two fifths over a few snapshots.
      let d = 0;
      for (let shot = 0; shot < 6; shot++) {
        await page.waitForTimeout(400);
        const px = await pixels(page);
        const w = (await page.evaluate(() => document.getElementById("view").width));
        const h = px.length / 4 / w;
        const fifth = Math.floor(w / 5);
        let s = 0;
        for (let y = Math.floor(h * 0.3); y < Math.floor(h * 0.7); y++) {
          const row = y * w * 4;
          for (let x = 0; x < fifth; x++) for (let c = 0; c < 3; c++) s += Math.abs(px[row + x * 4 + c] - px[row + (x + fifth) * 4 + c]);
        }
        d = Math.max(d, s);
      }
      check(d > 1000, `${t.from} -> ${t.to}: the five patterns play side by side (I and II differ during the change)`);
      await page.screenshot({ path: join(outDir, "experiment_2.png") });
      await page.evaluate(() => { window.experiment.tick("I"); window.experiment.tick("V"); });
    }
    await page.evaluate(() => { window.experiment.setDuration(0.3); window.experiment.click("setshort"); window.experiment.setDuration(1.2); window.experiment.click("setlong"); window.experiment.click("judged"); });
  }
  check((await page.evaluate(() => window.experiment.phase)) === "done", "the session ends");
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#save")]);
  const saved = join(outDir, "scripted.json");
  await download.saveAs(saved);
  const results = JSON.parse(readFileSync(saved, "utf8"));
  check(results.format === "facebake-subject-1" && results.subject === "scripted", "the saved file is a subject file");
  check(results.expressions.length === 6 && results.transitions.length === 12, "it holds every answer");
  check(JSON.stringify(results.transitions[0].unnatural) === '["I","V"]', "the ticked patterns are recorded");
  check(errors.length === 0, `no page errors${errors.length ? ": " + errors.join("; ") : ""}`);
  // Round trip: decide → FACS file → bake --facs.
  const facs = join(outDir, "decided.facs.toml");
  const d = spawnSync(bin, ["decide", saved, "-o", facs], { encoding: "utf8" });
  check(d.status === 0, `facebake decide takes the saved file${d.status ? ": " + d.stderr : ""}`);
  const text = readFileSync(facs, "utf8");
  const happy = /id = "happiness"[\s\S]*?rates = \{([^}]*)\}/.exec(text)?.[1] || "";
  const z = Number(/zygomaticus_major = ([\d.]+)/.exec(happy)?.[1]);
  check(Math.abs(z - settings.happiness.zygomaticus_major) < 1e-6, `the decided happiness row holds the subject's setting (zygomaticus major ${z})`);
  const b = spawnSync(bin, ["bake", "--facs", facs, "--sets", "expressions", "--clips", "none", "--out-dir", join(outDir, "bake")], { encoding: "utf8" });
  check(b.status === 0 && /validation passed/.test(b.stdout), `bake --facs takes the decided tables${b.status ? ": " + b.stderr : ""}`);
  writeFileSync(join(outDir, "experiment.json"), JSON.stringify({ settings, results }, null, 1));
} finally {
  await browser.close();
  server.kill();
}
console.log(failures ? `${failures} experiment checks failed` : "experiment page: all checks passed");
process.exit(failures ? 1 : 0);
