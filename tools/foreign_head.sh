#!/usr/bin/env bash
# A head no one here made, rigged: MediaPipe's canonical face mesh (Apache-2.0,
# Google; 468 vertices, a face without eyes, teeth or tongue) from the npm package
# @mediapipe/face_mesh, fetched into target/foreign (never committed), fitted from
# tools/foreign_head.lm.toml, baked (facebake validates the bake), read by the
# Khronos glTF Validator, and held to inspect's visible gate.
#   [GATES=visible] tools/foreign_head.sh [OUT_DIR]     (default target/foreign)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/foreign}
bin=${BIN:-target/release/facebake}
pkg=@mediapipe/face_mesh@0.4.1657299874
mkdir -p "$out"
if [ ! -f "$out/face.obj" ]; then
  tgz=$(cd "$out" && npm pack "$pkg" --silent)
  mkdir -p "$out/pkg"
  tar xzf "$out/$tgz" -C "$out/pkg"
  grep -q '"license": "Apache-2.0"' "$out/pkg/package/package.json"
  python3 tools/foreign_head.py "$out/pkg/package" "$out/face.obj"
fi
"$bin" fit "$out/face.obj" --unit 0.01 --landmarks tools/foreign_head.lm.toml -o "$out/face.rig.toml"
"$bin" bake --mesh "$out/face.obj" --unit 0.01 --rig "$out/face.rig.toml" --out-dir "$out/bake"
node tools/gltf_validate.mjs "$out/bake/face.glb"
"$bin" inspect --mesh "$out/face.obj" --unit 0.01 --rig "$out/face.rig.toml" --gates "${GATES:-visible}" --json "$out/inspect.json"
