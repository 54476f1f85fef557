// Builds the offline viewer into assets/viewer/ (committed; `facebake view` embeds it,
// src/cli/view.rs): the page, its script and style, and the three.js modules it imports
// (copied from node_modules, following their relative imports, with three.js's
// licence), resolved through an import map. No network at run time.
//   node viewer/build.mjs [OUT_DIR]    (from tools/, after `npm ci`; default ../assets/viewer)
// tools/test.sh builds into a temporary folder and compares it with assets/viewer.
import { copyFileSync, mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { dirname, join, relative, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const three = resolve(here, "../node_modules/three");
const dist = resolve(process.argv[2] || join(here, "../../assets/viewer"));
const entries = ["build/three.module.js", "examples/jsm/loaders/GLTFLoader.js", "examples/jsm/controls/OrbitControls.js"];

rmSync(dist, { recursive: true, force: true });
const copied = new Set();
function copyModule(rel) {
  if (copied.has(rel)) return;
  copied.add(rel);
  const src = join(three, rel);
  const dst = join(dist, "three", rel);
  mkdirSync(dirname(dst), { recursive: true });
  copyFileSync(src, dst);
  // Follow relative imports ('./x.js', '../y.js'); bare 'three' goes through the import map.
  const text = readFileSync(src, "utf8");
  for (const m of text.matchAll(/(?:^|[\s;])(?:import|export)\s[^'"]*?from\s*['"](\.{1,2}\/[^'"]+)['"]/gm)) {
    copyModule(relative(three, resolve(dirname(src), m[1])));
  }
}
entries.forEach(copyModule);
copyFileSync(join(three, "LICENSE"), join(dist, "three", "LICENSE"));
const version = JSON.parse(readFileSync(join(three, "package.json"), "utf8")).version;
const importMap = JSON.stringify({ imports: { three: "./three/build/three.module.js", "three/addons/": "./three/examples/jsm/" } });
for (const page of ["index.html", "experiment.html", "pick.html"]) {
  const html = readFileSync(join(here, page), "utf8")
    .replace("<!-- importmap -->", `<script type="importmap">${importMap}</script>`)
    .replace("{{THREE_VERSION}}", version);
  writeFileSync(join(dist, page), html);
}
for (const f of ["viewer.js", "viewer.css", "face.js", "experiment.js", "experiment.css", "pick.js", "pick.css"]) copyFileSync(join(here, f), join(dist, f));
console.log(`viewer built: ${relative(process.cwd(), dist)} (three ${version}, ${copied.size} modules)`);
