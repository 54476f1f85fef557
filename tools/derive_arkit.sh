#!/usr/bin/env bash
# Derive the ARKit set's recipes again: every shape of assets/sets/arkit.solve.toml
# solved from its Face Units sculpt over the muscles FACS gives it, written to
# assets/sets/arkit.toml (docs/MODEL.md "ARKit recipes by solve"). tests/face_sets.rs
# fails while the committed set differs from what this writes.
#   tools/derive_arkit.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
target/release/facebake solve --derive assets/sets/arkit.solve.toml --recipe assets/sets/arkit.toml
