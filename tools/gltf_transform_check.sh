#!/usr/bin/env bash
# gltf-transform 4.5 re-saves of a bake, read by facebake validate:
# - `quantize` of positions and texture coordinates (normals kept float32): the
#   re-save validates, within the tolerances its rounding allows (exit 0);
# - `quantize`, `meshopt` and `optimize` with their defaults (normals quantized
#   too): read, positions within tolerance; normal deltas beyond [-1, 1] (the
#   eyelids closing, the jaw sideways) do not fit KHR_mesh_quantization's
#   normalized integers and are clamped by the re-save, so validation fails on
#   normals only (exit 1, "normal off by").
#   tools/gltf_transform_check.sh target/release/facebake out/facebake_head.glb WORKDIR
set -euo pipefail
bin=$1 glb=$2 work=$3
gt=tools/node_modules/.bin/gltf-transform
mkdir -p "$work"
"$gt" quantize --pattern '{POSITION,TEXCOORD_*}' "$glb" "$work/gt_positions.glb" >/dev/null
"$bin" validate "$work/gt_positions.glb" --json "$work/gt_positions.json"
for c in quantize meshopt optimize; do
  "$gt" "$c" "$glb" "$work/gt_$c.glb" >/dev/null
  set +e
  "$bin" validate "$work/gt_$c.glb" --json "$work/gt_$c.json" >"$work/gt_$c.out" 2>"$work/gt_$c.err"
  rc=$?
  set -e
  if [ "$rc" -ne 1 ] || ! grep -q "normal off by" "$work/gt_$c.err" || grep -q "position off by" "$work/gt_$c.err"; then
    echo "gltf_transform_check: gltf-transform $c: expected exit 1 with normal errors only, got exit $rc:" >&2
    cat "$work/gt_$c.err" >&2
    exit 1
  fi
  echo "gltf_transform_check: gltf-transform $c: read; positions within tolerance; $(grep -o 'normal off by [0-9.]*°' "$work/gt_$c.err" | sort -t' ' -k4 -n | tail -1) (clamped normal deltas)"
done
