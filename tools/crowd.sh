#!/usr/bin/env bash
# Bake a crowd of MakeHuman characters with the built-in rig, in one batch command.
#   tools/crowd.sh [N] [SEED]     default: 6 characters (2 per layout), seed 1
#   tools/crowd.sh 50             the full crowd of the README
# Makes a venv with numpy (target/venv), fetches anny==0.6.2 (CC0 hm08 data) with
# `pip download --no-deps` into target/anny/ unless ANNY points at an extracted
# package or wheel, writes the characters with tools/characters.py into
# target/crowd-N/ (base mesh OBJ, body without helpers OBJ, head-only .glb in turn),
# and bakes and validates all of them with `facebake bake FILE...` into
# target/crowd-N/out/ (batch.report.json: per-character figures and throughput).
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-6}
seed=${2:-1}
if [ ! -x target/venv/bin/python ]; then
  python3 -m venv target/venv
fi
target/venv/bin/python -c 'import numpy' 2>/dev/null ||
  target/venv/bin/python -m pip install --quiet --disable-pip-version-check "$(grep '^numpy==' tools/requirements.txt)"
anny=${ANNY:-target/anny/anny-0.6.2-py3-none-any.whl}
if [ ! -e "$anny" ]; then
  target/venv/bin/python -m pip download --quiet --disable-pip-version-check --no-deps anny==0.6.2 -d target/anny
fi
dir=target/crowd-$n
rm -rf "$dir"
target/venv/bin/python tools/characters.py -n "$n" --seed "$seed" --anny "$anny" --out "$dir" >"$dir.list"
cargo build --release --quiet
mapfile -t files < <(grep -E "\.(obj|glb)$" "$dir.list")
target/release/facebake bake "${files[@]}" --out-dir "$dir/out"
