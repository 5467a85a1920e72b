#!/usr/bin/env bash
# Static checks run before every commit and by CI after the tests:
# formatting, clippy with warnings denied, docs with warnings denied, and a grep that
# keeps wall clocks, thread RNGs, hash-map iteration and fused multiply-adds out of
# the simulation code (docs/design.md §5).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all --check

echo "== cargo clippy -D warnings"
cargo clippy --all-targets --quiet -- -D warnings

echo "== cargo doc -D warnings"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet

echo "== determinism grep"
pure="src/dynamics src/control src/planning src/node src/rng.rs src/formation.rs src/geometry.rs src/validation.rs src/show src/spatial.rs src/analysis/metrics.rs src/transport/sequential.rs src/hosts src/bridge/mod.rs"
if grep -rnE 'HashMap|HashSet|Instant::|SystemTime|thread_rng|rand::random|mul_add' $pure; then
  echo "check.sh: the lines above use a wall clock, a thread RNG, a hash map or mul_add" \
       "in simulation code; see docs/design.md §5" >&2
  exit 1
fi
echo "check.sh: all checks passed"
