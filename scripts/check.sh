#!/usr/bin/env bash
# Static checks run before every commit and by CI after the tests:
# formatting, clippy with warnings denied, docs with warnings denied, and a grep that
# keeps wall clocks, thread RNGs, hash-map iteration and fused multiply-adds out of
# the simulation code (docs/design.md §5), and one that keeps threads the core was not
# handed out of swarmshow-core.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all --check

echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --quiet -- -D warnings

echo "== cargo doc -D warnings"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

echo "== determinism grep"
# The whole core crate, and the transport's pieces that decide what a flight computes.
pure="crates/core/src crates/transport/src/sequential.rs crates/transport/src/hosts crates/transport/src/bridge/mod.rs"
if grep -rnE 'HashMap|HashSet|Instant::|SystemTime|thread_rng|rand::random|mul_add' $pure; then
  echo "check.sh: the lines above use a wall clock, a thread RNG, a hash map or mul_add" \
       "in simulation code; see docs/design.md §5" >&2
  exit 1
fi
echo "== the core crate's dependencies (docs/design.md §1)"
bad=$(cargo tree -p swarmshow-core -e normal --prefix none | grep -oE '^(iceoryx2|zenoh|clap|zip|parquet|indicatif|signal-hook|plotters)[a-z0-9_-]* ' | sort -u || true)
if [ -n "$bad" ]; then
  echo "check.sh: swarmshow-core depends on: $bad" >&2
  exit 1
fi

echo "== the core starts no thread"
# The core runs only on the threads its caller hands it (swarmshow_core::workers); its
# tests too, so the whole of crates/core/src is searched. grep exits 1 when nothing
# matches; 0 (a match) and 2 (an error, e.g. a moved directory) both fail.
status=0
grep -rnE 'std::thread|available_parallelism' crates/core/src || status=$?
if [ "$status" -ne 1 ]; then
  echo "check.sh: the lines above start or size threads in swarmshow-core (or the grep" \
       "failed); take a swarmshow_core::workers::Workers from the caller instead" >&2
  exit 1
fi

echo "check.sh: all checks passed"
