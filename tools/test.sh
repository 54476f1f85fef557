#!/usr/bin/env bash
# The whole test suite, from a fresh clone: installs the real readers it needs
# (npm: gltf-validator, three; PyPI: trimesh, pymeshlab, pygltflib, numpy), runs
# the Rust tests, bakes the built-in head, and checks the result with every reader.
#   tools/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
passed=0
failed=0
step() {
  local name=$1
  shift
  echo "== $name"
  if "$@"; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAILED: $name"; fi
}

echo "== installing readers"
(cd tools && npm ci --no-audit --no-fund --loglevel=error)
# PyPI readers go into a virtual environment under target/, never into the system
# Python (Debian's refuses pip: PEP 668). Debian needs python3-venv for this.
venv=target/venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || {
    echo "python3 -m venv failed: install Debian/Ubuntu's python3-venv (apt-get install python3-venv)"
    exit 1
  }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r tools/requirements.txt
py="$venv/bin/python"

step "cargo fmt --check" cargo fmt --check
step "cargo clippy" cargo clippy --all-targets --quiet -- -D warnings
# cargo test includes the hostile-file corpus and the fixed-seed fuzz pass
# (tests/fuzz.rs, tests/validate_corpus.rs: well under 60 s per target).
step "cargo test" cargo test --release
cargo build --release --quiet
bin=target/release/facebake
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
step "bake the built-in head" "$bin" bake --out-dir "$work"
glb="$work/facebake_head.glb"
step "bake .gltf + .bin, CUBICSPLINE" "$bin" bake --out-dir "$work/gltf" --format gltf --interpolation cubicspline --clips onsets,emotions --emotion 33 --emotion hidden_sadness
step "bake pattern V, longest times" "$bin" bake --out-dir "$work/v" --pattern V --time longest --clips onsets,emotions --sets muscles
step "eval OBJs" "$bin" eval --expression happiness -o "$work/happiness.obj"
step "Khronos glTF Validator" node tools/gltf_validate.mjs "$glb" "$work/gltf/facebake_head.gltf" "$work/v/facebake_head.glb"
step "three.js GLTFLoader + AnimationMixer" node tools/threejs_check.mjs "$glb" "$work/threejs.json"
step "pygltflib, trimesh, pymeshlab" "$py" tools/python_check.py "$glb" "$work/happiness.obj" --positions "$work/pygltflib.json"
step "facebake validate (+ three.js, pygltflib positions)" "$bin" validate "$glb" --external "$work/threejs.json" --external "$work/pygltflib.json"
step "pygltflib, trimesh, pymeshlab (CUBICSPLINE .gltf)" "$py" tools/python_check.py "$work/gltf/facebake_head.gltf" "$work/happiness.obj" --positions "$work/pygltflib_cubic.json"
step "validate the CUBICSPLINE .gltf (+ pygltflib positions)" "$bin" validate "$work/gltf/facebake_head.gltf" --external "$work/pygltflib_cubic.json"
if command -v blender >/dev/null; then
  step "Blender glTF importer" blender -b --factory-startup --python tools/blender_check.py -- "$glb" "$work/blender.json"
  step "facebake validate (Blender positions)" "$bin" validate "$glb" --external "$work/blender.json"
else
  echo "== Blender not installed: skipping the Blender importer check (apt-get install blender python3-numpy)"
fi
echo "checks: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
