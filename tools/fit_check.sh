#!/usr/bin/env bash
# `facebake fit` on MakeHuman characters with their topology taken away (docs/FIT.md
# "What was measured"): two of tools/fit_crowd.py's cast far apart (a girl, an old
# man), each remeshed by pymeshlab isotropic remeshing and quadric decimation,
# shuffled, rotated, in mm, cm or m and moved, fitted from its landmarks, baked, and
# its shapes compared with the native hm08 rig's on the same character
# (examples/fit_compare: median per-target RMS at most MEDIAN of the target's
# largest displacement). Each turned isotropic remesh is also fitted with no
# landmarks at all, and the pose found must be within 5° and 5 mm of the true one
# (tools/pose_check.py). inspect's visible-skin and blink gates must pass on an
# upright copy of each isotropic remesh (docs/FIT.md).
#
#   tools/fit_check.sh [OUT] [MEDIAN]       (default target/fit-check, 0.07)
#
# Needs target/venv with tools/requirements.txt (tools/test.sh makes it) and the
# release binary and example (cargo build --release --example fit_compare).
set -euo pipefail
out=${1:-target/fit-check}
median=${2:-0.07}
py=target/venv/bin/python
bin=target/release/facebake
compare=target/release/examples/fit_compare
cast=child-f,old-m
rm -rf "$out"
mkdir -p "$out"
# One line per head: native, head, landmarks, transform, unit, vertices.
"$py" tools/fit_crowd.py --out "$out/turned" --only "$cast" --topologies iso,dec | grep -- '-native.obj ' >"$out/turned.list"
"$py" tools/fit_crowd.py --out "$out/upright" --only "$cast" --topologies iso --upright | grep -- '-native.obj ' >"$out/upright.list"
fit() { # HEAD LM UNIT: fit and bake; prints the fit's wall seconds
  local head=$1 lm=$2 unit=$3 stem=${1%.obj}
  local t0 t1
  t0=$(date +%s.%N)
  "$bin" fit "$head" --unit "$unit" --landmarks "$lm" -o "$stem.rig.toml" >"$stem.fit.txt"
  t1=$(date +%s.%N)
  "$bin" bake --mesh "$head" --unit "$unit" --rig "$stem.rig.toml" --out-dir "$stem.out" --clips none >"$stem.bake.txt" 2>&1
  echo "$t1 - $t0" | bc
}
status=0
while read -r native head lm json unit vertices; do
  seconds=$(fit "$head" "$lm" "$unit")
  printf '%s (%s vertices, fit %.1f s): ' "$(basename "$head")" "$vertices" "$seconds"
  "$compare" "$native" "$head" "${head%.obj}.rig.toml" "$json" "$median" >"${head%.obj}.compare.txt" 2>/dev/null || status=1
  grep -v "^  failing" "${head%.obj}.compare.txt" | cut -f3-6
done <"$out/turned.list"
grep -- '-iso.obj ' "$out/turned.list" | while read -r native head lm json unit vertices; do
  stem=${head%.obj}
  printf '%s with no landmarks: ' "$(basename "$head")"
  if "$bin" fit "$head" --unit "$unit" --save-landmarks "$stem.found.lm.toml" -o "$stem.found.rig.toml" >"$stem.found.txt" 2>&1; then
    "$py" tools/pose_check.py "$stem.found.lm.toml" "$lm" "$json" 5 5 || exit 1
  else
    grep -m1 error "$stem.found.txt"
    exit 1
  fi
done || status=1
while read -r native head lm json unit vertices; do
  fit "$head" "$lm" "$unit" >/dev/null
  echo "inspect $(basename "$head") (upright):"
  report=${head%.obj}.inspect.txt
  "$bin" inspect --mesh "$head" --unit "$unit" --rig "${head%.obj}.rig.toml" --gates visible,blink --clips none >"$report" 2>&1 || status=1
  grep -E "^  (visible|blink) |^             AU45" "$report" || true
done <"$out/upright.list"
exit $status
