#!/usr/bin/env bash
# Imports a baked .glb with Godot 3's glTF importer (Debian godot3-server, headless)
# and checks it against the file's own glTF JSON (tools/gltf_expect.mjs) with
# tools/godot_check.gd: blend shape names and order on the MeshInstance, the
# AnimationPlayer's animations, and one sampled weight after seek(t, true); writes
# the positions of a few targets at weight 1 as Godot imported them (OUT.json, for
# `facebake validate FILE --external OUT.json`, which compares them with the model).
#   tools/godot_check.sh out/facebake_head.glb out/godot.json
# The editor's importer (`--editor --quit`) never exits on its own: an export of
# a resource pack (--export-pack) runs the import and exits. Exit 0 pass, 1 mismatch,
# 2 bad input or no Godot.
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: tools/godot_check.sh FILE.glb OUT.json" >&2
  exit 2
fi
file=$1
out=$2
tools=$(cd "$(dirname "$0")" && pwd)
godot=${GODOT:-godot3-server}
if ! command -v "$godot" >/dev/null; then
  echo "godot_check: $godot not found (apt-get install godot3-server)" >&2
  exit 2
fi
case $file in
  *.glb) ;;
  *) echo "godot_check: $file: expected a .glb" >&2; exit 2 ;;
esac
if [ ! -r "$file" ]; then
  echo "godot_check: $file: cannot be read" >&2
  exit 2
fi
project=$(mktemp -d)
trap 'rm -rf "$project"' EXIT
cp "$file" "$project/"
node "$tools/gltf_expect.mjs" "$file" "$project/expect.json"
cp "$tools/godot_check.gd" "$project/"
printf 'config_version=4\n\n[application]\n\nconfig/name="facebake_godot_check"\n' >"$project/project.godot"
printf '[preset.0]\n\nname="pck"\nplatform="Linux/X11"\nrunnable=true\nexport_filter="all_resources"\ninclude_filter=""\nexclude_filter=""\nexport_path=""\n' >"$project/export_presets.cfg"
if ! timeout 120 "$godot" --path "$project" --export-pack pck "$project/import.pck" >"$project/import.log" 2>&1; then
  tail -20 "$project/import.log" >&2
  echo "godot_check: $file: the Godot import (--export-pack) failed" >&2
  exit 1
fi
# Godot prints locale and leak warnings on every run: keep the check's own lines.
status=0
timeout 120 "$godot" --path "$project" -s res://godot_check.gd >"$project/check.log" 2>&1 || status=$?
grep -E '^godot_check|SCRIPT ERROR|Parse Error|At: res://' "$project/check.log" || true
if [ "$status" -ne 0 ]; then exit "$status"; fi
grep -q '^godot_check: .*: MeshInstance ' "$project/check.log" || { echo "godot_check: $file: the Godot script printed no result" >&2; tail -20 "$project/check.log" >&2; exit 1; }
node "$tools/godot_positions.mjs" "$project/positions.bin" "$file" "Godot $("$godot" --version 2>/dev/null | head -1)" "$out"
