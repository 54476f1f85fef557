#!/usr/bin/env bash
# The whole test suite, from a fresh clone: installs the real readers it needs
# (npm: gltf-validator, three, @babylonjs/core + loaders, playwright-core; PyPI: trimesh,
# pymeshlab, pygltflib, numpy), runs the Rust tests, bakes the built-in head and a crowd
# of 6 MakeHuman characters (tools/crowd.sh: PyPI anny==0.6.2, numpy in target/venv),
# and checks the results with every reader (Blender and Godot 3 where installed), the
# committed viewer page against its build, and the viewer in headless Chromium.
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
# The face sets with the muscle basis and its onset clips, so engines also sample
# an animation of a file that holds ARKit's and the visemes' names.
step "bake the face sets: ARKit 52, visemes + VRM presets, with the muscle basis" "$bin" bake --sets muscles,arkit,visemes --clips onsets --out-dir "$work/sets"
sets="$work/sets/facebake_head.glb"
step "face sets: the default rig passes the visible-skin, inner-surface, crease, blink and eye-corner gates (report with the Face Units comparison as JSON)" "$bin" inspect --sets arkit,visemes --clips none --gates visible,inner,crease,blink,corners --json "$work/inspect_sets.json"
# Seed 1's crowd is held to the gates; a crowd whose seed changes with the commit is
# baked and validated too, its gates reported (docs/CROWD.md: about 91 % of unseen
# characters pass visible, inner and blink, so six at once would fail every other run).
step "crowd: 6 MakeHuman characters (base mesh, body, head .glb; seed 1) baked and validated in one batch, each passing the visible-skin, blink and mouth gates (a lip line not found fails the mouth gate)" env STRICT=1 GATES=visible,blink,mouth tools/crowd.sh 6 1
step "Khronos glTF Validator on the crowd" bash -c 'node tools/gltf_validate.mjs target/crowd-6/out/*.glb'
step "fit crowd: 2 MakeHuman characters remeshed (pymeshlab isotropic, quadric decimation), shuffled, rotated, in mm/cm/m, fitted, baked and compared with the native rig (median per-target RMS ≤ 4 %); the isotropic ones fitted with no landmarks (pose within 5° and 5 mm) and, upright, through inspect's visible and blink gates" bash -c 'cargo build --release --quiet --example fit_compare && tools/fit_check.sh target/fit-check 0.04'
step "inspect: the default rig passes every default gate: visible-skin, inner-surface, crease, sculpt, blink, eye-corner and neck (full report as JSON)" "$bin" inspect --json "$work/inspect.json"
step "inspect: the seed rig's figures (gates off)" "$bin" inspect --rig seed --gates none --clips none --json "$work/inspect_seed.json"
step "eval OBJs" "$bin" eval --expression happiness -o "$work/happiness.obj"
step "bake --compress meshopt (EXT_meshopt_compression, KHR_mesh_quantization), validated" "$bin" bake --compress meshopt --out-dir "$work/meshopt"
packed="$work/meshopt/facebake_head.glb"
step "meshopt bake: Khronos glTF Validator, three.js (MeshoptDecoder) and Babylon.js positions, facebake validate of both" bash -c "node tools/gltf_validate.mjs '$packed' && node tools/threejs_check.mjs '$packed' '$work/threejs_meshopt.json' && node tools/babylon_check.mjs '$packed' '$work/babylon_meshopt.json' && '$bin' validate '$packed' --external '$work/threejs_meshopt.json' --external '$work/babylon_meshopt.json'"
step "gltf-transform 4.5 re-saves of the default bake read by facebake validate: quantize of positions validates; quantize, meshopt, optimize fail on the normal deltas they clamp, positions within tolerance" tools/gltf_transform_check.sh "$bin" "$glb" "$work/gltf_transform"
step "Khronos glTF Validator" node tools/gltf_validate.mjs "$glb" "$work/gltf/facebake_head.gltf" "$work/v/facebake_head.glb" "$sets"
step "three.js GLTFLoader + AnimationMixer" node tools/threejs_check.mjs "$glb" "$work/threejs.json"
step "bake --into (tests/into.rs's character and VRM 1.0/0.x avatars): Khronos validator, three.js positions against facebake eval, three-vrm presets" node tools/into_check.mjs target/into-check
step "Babylon.js glTF loader (NullEngine): morph targets, animation groups, a sampled influence, positions of 5 targets" node tools/babylon_check.mjs "$glb" "$work/babylon.json"
step "facebake validate (Babylon.js positions)" "$bin" validate "$glb" --external "$work/babylon.json"
step "three.js and Babylon.js on the face sets" bash -c "node tools/threejs_check.mjs '$sets' '$work/threejs_sets.json' && node tools/babylon_check.mjs '$sets' '$work/babylon_sets.json'"
step "facebake validate the face sets (+ three.js, Babylon.js positions)" "$bin" validate "$sets" --external "$work/threejs_sets.json" --external "$work/babylon_sets.json"
step "pygltflib, trimesh, pymeshlab" "$py" tools/python_check.py "$glb" "$work/happiness.obj" --positions "$work/pygltflib.json"
step "facebake validate (+ three.js, pygltflib positions)" "$bin" validate "$glb" --external "$work/threejs.json" --external "$work/pygltflib.json"
step "pygltflib, trimesh, pymeshlab (CUBICSPLINE .gltf)" "$py" tools/python_check.py "$work/gltf/facebake_head.gltf" "$work/happiness.obj" --positions "$work/pygltflib_cubic.json"
step "validate the CUBICSPLINE .gltf (+ pygltflib positions)" "$bin" validate "$work/gltf/facebake_head.gltf" --external "$work/pygltflib_cubic.json"
step "render --from the bake: target sheets and a clip preview" "$bin" render --from "$glb" --targets --clip emotion_01_surprise -o "$work/render"
step "render --from the face sets: the ARKit and viseme sheets" "$bin" render --from "$sets" --targets -o "$work/render_sets"
step "render --clip from the model, pattern IV" "$bin" render --clip emotion_01_surprise --pattern IV -o "$work/render_iv"
step "vdm: float32 object space, half tangent space" bash -c "'$bin' vdm --target EXPR_happiness --target AU12_lip_corner_puller_L --resolution 512 -o '$work/vdm' && '$bin' vdm --target EXPR_surprise --resolution 256 --precision half --space tangent -o '$work/vdm_half'"
# The OpenEXR Python bindings in their own venv (never the system Python).
step "OpenEXR (PyPI openexr) reads the VDMs" bash -c "{ [ -x target/venv-vdm/bin/python ] || python3 -m venv target/venv-vdm; } && target/venv-vdm/bin/pip install --quiet --disable-pip-version-check openexr numpy && target/venv-vdm/bin/python tools/vdm_check.py '$work/vdm' '$work/vdm_half'"
# The page inside the binary is committed (assets/viewer); it must be what its sources build.
step "assets/viewer is the build of tools/viewer" bash -c "node tools/viewer/build.mjs '$work/viewer' >/dev/null && diff -r assets/viewer '$work/viewer'"
if [ -x "${CHROMIUM:-/usr/bin/chromium}" ]; then
  # The page served from inside the binary. Screenshots and figures (page load time,
  # frame rate, the head's margins) stay in target/viewer-test/.
  step "viewer page in headless Chromium" node tools/viewer_check.mjs "$bin" "$glb" target/viewer-test
  # A scripted subject runs the paper's two experiments on the page; the saved file goes
  # through decide into bake --facs (the bake holds the muscle targets the sliders drive).
  step "experiment page in headless Chromium: a scripted subject, decide, bake --facs" node tools/experiment_check.mjs "$bin" "$glb" target/experiment-test
  # Landmarks clicked on the built-in head as an OBJ, saved through the server, fitted.
  step "landmark picking page in headless Chromium: clicks, save, fit" node tools/pick_check.mjs "$bin" target/pick-test
else
  echo "== Chromium not installed: skipping the viewer browser test (apt-get install chromium)"
fi
if command -v blender >/dev/null; then
  step "Blender glTF importer" blender -b --factory-startup --python tools/blender_check.py -- "$glb" "$work/blender.json"
  step "facebake validate (Blender positions)" "$bin" validate "$glb" --external "$work/blender.json"
  step "Blender on the bake --into character: shape keys on the head only, positions against facebake eval" blender -b --factory-startup --python tools/blender_into_check.py -- target/into-check
  step "Blender on the face sets (+ facebake validate of its positions)" bash -c "blender -b --factory-startup --python tools/blender_check.py -- '$sets' '$work/blender_sets.json' >/dev/null && '$bin' validate '$sets' --external '$work/blender_sets.json'"
  # The add-on zip as `facebake blender-addon` writes it, installed by Blender's own
  # installer into a scratch scripts folder; the first crowd OBJ and head .glb too.
  crowd=$(grep -m1 -E "\.obj$" target/crowd-6.list 2>/dev/null; grep -m1 -E "\.glb$" target/crowd-6.list 2>/dev/null || true)
  step "Blender add-on: Bake with facebake on the built-in head and crowd characters, File > Import of the bake (shape keys against eval, a slider after frame_set, muted NLA tracks, no active action)" bash -c "set -o pipefail; '$bin' blender-addon -o '$work/facebake_blender.zip' >/dev/null && python3 -m zipfile -t '$work/facebake_blender.zip' >/dev/null && '$bin' eval --au 12=0 -o '$work/neutral.obj' >/dev/null && BLENDER_USER_SCRIPTS='$work/blender-scripts' blender -b --factory-startup --python tools/blender_addon_check.py -- '$work/facebake_blender.zip' '$bin' '$work/neutral.obj' '$work/happiness.obj' '$glb' $(echo $crowd) | grep blender_addon_check"
else
  echo "== Blender not installed: skipping the Blender importer and add-on checks (apt-get install blender python3-numpy)"
fi
if command -v godot3-server >/dev/null; then
  step "Godot 3 glTF importer: blend shapes, AnimationPlayer, a sampled weight, positions of 5 targets" tools/godot_check.sh "$glb" "$work/godot.json"
  step "facebake validate (Godot positions)" "$bin" validate "$glb" --external "$work/godot.json"
  step "Godot 3 on the face sets (+ facebake validate of its positions)" bash -c "tools/godot_check.sh '$sets' '$work/godot_sets.json' && '$bin' validate '$sets' --external '$work/godot_sets.json'"
else
  echo "== Godot not installed: skipping the Godot importer check (apt-get install godot3-server)"
fi
step "a head no one here made: MediaPipe's canonical face (npm @mediapipe/face_mesh, Apache-2.0) fetched, fitted, baked, Khronos-validated, held to inspect's visible gate" tools/foreign_head.sh "$work/foreign"
commit=$(git rev-parse --short=6 HEAD 2>/dev/null || echo 0)
crowd_seed=$(( 0x$commit % 100000 + 1 ))
step "crowd of 6 unseen characters (seed $crowd_seed, from the commit): baked and validated; visible, inner and blink reported" env GATES=visible,inner,blink tools/crowd.sh 6 "$crowd_seed"
echo "checks: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
