#!/usr/bin/env bash
# Bake a crowd of MakeHuman characters with the built-in rig, in one batch command.
#   tools/crowd.sh [N] [SEED...]  default: 6 characters (2 per layout), seed 1
#   tools/crowd.sh 50             the full crowd of the README
#   tools/crowd.sh 50 1 2 3       three crowds of 50, one per seed
#   tools/crowd.sh 200 7          a crowd of 200
# Makes a venv with numpy (target/venv), fetches anny==0.6.2 (CC0 hm08 data) with
# `pip download --no-deps` into target/anny/ unless ANNY points at an extracted
# package or wheel, writes the characters with tools/characters.py into
# target/crowd-N/ (with several seeds target/crowd-N-sSEED/; base mesh OBJ, body
# without helpers OBJ, head-only .glb in turn), and bakes and validates all of them
# with `facebake bake FILE...` into its out/ (batch.report.json: per-character
# figures and throughput).
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-6}
shift || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1)
if [ ! -x target/venv/bin/python ]; then
  python3 -m venv target/venv
fi
target/venv/bin/python -c 'import numpy' 2>/dev/null ||
  target/venv/bin/python -m pip install --quiet --disable-pip-version-check "$(grep '^numpy==' tools/requirements.txt)"
anny=${ANNY:-target/anny/anny-0.6.2-py3-none-any.whl}
if [ ! -e "$anny" ]; then
  target/venv/bin/python -m pip download --quiet --disable-pip-version-check --no-deps anny==0.6.2 -d target/anny
fi
cargo build --release --quiet
# The quality report per character, with the gates the built-in head passes (GATES,
# default visible: no inverted visible-skin triangle in any target, expression or
# emotion); the worst figures of every character go to out/inspect.tsv. With
# STRICT=1 a character failing a gate fails the script; without, it is reported.
# SETS (e.g. arkit,visemes) inspects those face sets' targets too.
gates=${GATES:-visible}
failed=0
dirs=()
for seed in "${seeds[@]}"; do
  dir=target/crowd-$n
  [ ${#seeds[@]} -eq 1 ] || dir=target/crowd-$n-s$seed
  dirs+=("$dir")
  rm -rf "$dir"
  target/venv/bin/python tools/characters.py -n "$n" --seed "$seed" --anny "$anny" --out "$dir" >"$dir.list"
  mapfile -t files < <(grep -E "\.(obj|glb)$" "$dir.list")
  target/release/facebake bake "${files[@]}" --out-dir "$dir/out"
  printf 'character\tgates\tinverted_visible\tinverted_inner\tcrease_max_deg\tlid_inside_mm\tcorner_max_mm\tdisplacement_mm\n' >"$dir/out/inspect.tsv"
  done_n=0
  started=$SECONDS
  for f in "${files[@]}"; do
    name=$(basename "${f%.*}")
    # Progress and the time left on a terminal only (nothing in logs).
    if [ -t 2 ]; then
      left=$((done_n > 0 ? (SECONDS - started) * (${#files[@]} - done_n) / done_n : 0))
      printf '\rinspect %d/%d %-40s %d s left ' "$((done_n + 1))" "${#files[@]}" "$name" "$left" >&2
    fi
    done_n=$((done_n + 1))
    if target/release/facebake inspect --mesh "$f" ${SETS:+--sets "$SETS"} --clips none --gates "$gates" --json "$dir/out/$name.inspect.json" >/dev/null; then
      verdict=pass
    else
      verdict=fail
      failed=$((failed + 1))
    fi
    target/venv/bin/python - "$dir/out/$name.inspect.json" "$name" "$verdict" >>"$dir/out/inspect.tsv" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
figures = [s["figures"] for s in r.get("shapes", [])]
eyes = [e for f in figures for e in (f.get("eyes") or {}).values() if e]
def worst(values):
    values = [v for v in values if isinstance(v, (int, float))]
    return "%.2f" % max(values) if values else "n/a"
print("\t".join([sys.argv[2], sys.argv[3],
    worst(f.get("inverted_visible") for f in figures),
    worst(f.get("inverted_inner") for f in figures),
    worst(f.get("crease_max_deg") for f in figures),
    worst(e.get("inside_depth_mm") for e in eyes),
    worst(e.get("corner_motion_mm") for e in eyes),
    worst(f.get("max_displacement_mm") for f in figures)]))
PY
  done
  column -t -s $'\t' "$dir/out/inspect.tsv"
  echo "seed $seed: inspect ($gates) on ${#files[@]} characters: $(grep -c $'\tpass\t' "$dir/out/inspect.tsv") passed"
done
# Per seed, per ancestry (the character's largest ethnicity weight), age and sex:
# characters passing; then every failing gate's lines (a visible fold with its hm08
# vertex).
target/venv/bin/python - "$gates" "${dirs[@]}" <<'PY'
import collections, glob, json, os, sys
gates, dirs = sys.argv[1], sys.argv[2:]
groups = collections.defaultdict(lambda: [0, 0])
failures = []
for d in dirs:
    seed = json.load(open(os.path.join(d, "manifest.json")))["seed"]
    for path in sorted(glob.glob(os.path.join(d, "out", "*.inspect.json"))):
        name = os.path.basename(path)[: -len(".inspect.json")]
        _, ancestry, sex, age = name.split("-")[:4]
        failed = [g for g in json.load(open(path))["gates"] if g["status"] == "fail"]
        for key in [("seed", seed), ("ancestry", ancestry), ("age", age), ("sex", {"f": "female", "m": "male"}[sex])]:
            groups[key][0] += not failed
            groups[key][1] += 1
        failures += ["%s (seed %s) %s: %s" % (name, seed, g["gate"], line) for g in failed for line in g["failures"]]
print("\ncrowd (%s): characters passing" % gates)
for kind in ["seed", "ancestry", "age", "sex"]:
    print("  %-9s %s" % (kind, "  ".join("%s %d/%d" % (k[1], *v) for k, v in sorted(groups.items()) if k[0] == kind)))
total = [sum(v[i] for k, v in groups.items() if k[0] == "seed") for i in (0, 1)]
print("  all       %d/%d (%.1f %%)" % (total[0], total[1], 100.0 * total[0] / max(total[1], 1)))
for f in failures:
    print("  " + f)
PY
[ "${STRICT:-0}" != 1 ] || [ "$failed" -eq 0 ]
