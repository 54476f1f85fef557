#!/usr/bin/env bash
# The fit's shapes against the native rig over the cast (docs/FIT.md "What was
# measured"): six of tools/fit_crowd.py's characters (child, heavy, old, each sex),
# each remeshed isotropically and decimated, shuffled, turned and in mm, cm or m;
# each fitted from its landmarks, baked and compared with examples/fit_compare as
# tools/fit_check.sh does. Prints one line per head, then the cast's three figures:
# the mean of the heads' median per-target RMS, the mean of their worst target's
# RMS, and how many targets are within both bounds (RMS ≤ 5 %, max ≤ 15 %).
# With FIT_CORRESPONDENCE=1 each head's correspondence against the true hm08 ids
# is printed too (a second fit per head). With FIT_OWN=1 each head is compared at
# perfect correspondence instead: the fit run with the character's own vertices of
# the same hm08 ids in place of the registration (what carrying the rig loses by
# itself; examples/fit_compare's FIT_OWN), that rig written as HEAD.own.rig.toml.
# FIT_ARGS are passed to each `facebake fit` (e.g. FIT_ARGS="--shape-prior none").
# With FIT_GATES=1 it instead makes an upright copy of each head (OUT/upright,
# once), fits it and runs inspect's visible and blink gates on it: one line per
# head, then how many heads pass both; exit 1 if any fails.
#
#   tools/fit_cast.sh [OUT]        (default target/fit-cast; its heads are made
#                                   once and kept, its fits made again each run)
#
# Needs target/venv with tools/requirements.txt, the release binary and example
# (cargo build --release --example fit_compare).
set -euo pipefail
out=${1:-target/fit-cast}
py=target/venv/bin/python
bin=target/release/facebake
compare=target/release/examples/fit_compare
mkdir -p "$out"
# LIST DIR [ARGS]: the cast made by tools/fit_crowd.py into DIR, its heads listed in
# LIST (native, head, landmarks, transform, unit, vertices), once.
cast() {
  local list=$1 dir=$2
  shift 2
  if [ ! -s "$list" ]; then
    "$py" tools/fit_crowd.py --out "$dir" --only child-f,child-m,heavy-f,heavy-m,old-f,old-m \
      --topologies iso,dec "$@" | grep -- '-native.obj ' >"$list.part"
    mv "$list.part" "$list"
  fi
}
if [ "${FIT_GATES:-0}" != 0 ]; then
  cast "$out/upright.list" "$out/upright" --upright
  failed=0 heads=0
  while read -r _ head lm _ unit _; do
    stem=${head%.obj}
    heads=$((heads + 1))
    if ! "$bin" fit "$head" --unit "$unit" --landmarks "$lm" ${FIT_ARGS:-} -o "$stem.rig.toml" >"$stem.fit.txt" 2>&1 </dev/null; then
      echo "$(basename "$head"): fit failed (see $stem.fit.txt)"
      failed=$((failed + 1))
      continue
    fi
    rc=0
    "$bin" inspect --mesh "$head" --unit "$unit" --rig "$stem.rig.toml" --gates visible,blink --clips none \
      >"$stem.inspect.txt" 2>&1 </dev/null || rc=$?
    if [ "$rc" -gt 1 ]; then
      echo "$(basename "$head"): inspect failed (see $stem.inspect.txt)"
    else
      printf '%s: %s\n' "$(basename "$head")" \
        "$(grep -E '^  (visible|blink) ' "$stem.inspect.txt" | awk '{printf "%s %s (%s of %s failing)  ", $1, $2, $5, $3}')"
    fi
    [ "$rc" -eq 0 ] || failed=$((failed + 1))
  done <"$out/upright.list"
  echo "gates: $((heads - failed)) of $heads heads pass every gate"
  exit $((failed > 0))
fi
cast "$out/heads.list" "$out/heads"
rm -f "$out/summary.txt"
while read -r native head lm json unit vertices; do
  stem=${head%.obj}
  t0=$(date +%s.%N)
  if [ -n "${FIT_OWN:-}" ]; then
    rig=$stem.own.rig.toml
    t1=$t0
    report=$stem.own
  else
    rig=$stem.rig.toml
    report=$stem
    "$bin" fit "$head" --unit "$unit" --landmarks "$lm" ${FIT_ARGS:-} -o "$rig" >"$stem.fit.txt"
    t1=$(date +%s.%N)
    rm -rf "$stem.out"
    "$bin" bake --mesh "$head" --unit "$unit" --rig "$rig" --out-dir "$stem.out" --clips none >"$stem.bake.txt" 2>&1
  fi
  # A median bound of 1 (100 %): the exit status says only whether it ran.
  env ${FIT_OWN:+FIT_OWN=$rig} "$compare" "$native" "$head" "$rig" "$json" 1 >"$report.compare.txt" 2>"$report.compare.err" || {
    echo "fit_compare failed on $head (see $report.compare.err)" >&2
    exit 1
  }
  line=$(grep -v "^  failing" "$report.compare.txt")
  printf '%s (%s vertices, fit %.1f s): %s\n' "$(basename "$head")" "$vertices" "$(echo "$t1 - $t0" | bc)" \
    "$(echo "$line" | cut -f3-5)"
  grep '^correspondence: ' "$report.compare.err" | sed 's/^/  /' || true
  echo "$line" >>"$out/summary.txt"
done <"$out/heads.list"
awk -F'\t' '{
    split($3, p, "[/ ]"); pass += p[1]; all += p[2];
    m = $4; sub(/median rms /, "", m); sub(/ %.*/, "", m); median += m;
    w = $5; sub(/worst rms /, "", w); sub(/ %.*/, "", w); worst += w; n++
  } END {
    printf "cast of %d heads: mean median RMS %.2f %%, mean worst RMS %.1f %%, %d of %d targets within both bounds\n",
      n, median / n, worst / n, pass, all
  }' "$out/summary.txt"
