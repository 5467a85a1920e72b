#!/usr/bin/env bash
# Start an N-drone swarmshow run by hand: one plant process and one process per drone,
# each an ordinary background job of this shell, so you can see (and change) how they
# are started: pin them with taskset, renice them, start some in another terminal.
# It flies the same flight (the same hash) as `swarmshow launch CONFIG --drones N`.
#
#   scripts/launch.sh CONFIG [N] [RUN_DIR]
#
#   CONFIG    scenario file (TOML)
#   N         generate a formation of N drones (as --drones N); omit or "-" to fly the
#             scenario's own drones
#   RUN_DIR   run directory to write (default runs/<run id>)
#
# Environment:
#   SWARMSHOW_BIN_DIR  where swarmshow-plant and swarmshow-drone are
#                      (default target/release, then target/debug)
#   SWARMSHOW_RUN_ID   run id ([A-Za-z0-9-]; default sh<pid>)
#   PLANT_WRAP         command prefix for the plant, e.g. "taskset -c 0"
#   DRONE_WRAP         command prefix for every drone, e.g. "nice -n 5"
#
# Steps: (1) `swarmshow-plant --prepare` plans and writes RUN_DIR (scenario.toml,
# plan.bin); (2) `swarmshow-plant --cleanup` removes what a killed run of the same id
# left in shared memory; (3) the plant starts in the background and waits for every
# drone; (4) the drones start; (5) the script waits for all of them and prints the
# summary's hash. Ctrl-C stops every process it started.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 3 ]]; then
    sed -n '2,13p' "$0" >&2
    exit 2
fi
config=$1
n=${2:--}
run=${SWARMSHOW_RUN_ID:-sh$$}
dir=${3:-runs/$run}

here=$(cd "$(dirname "$0")/.." && pwd)
bin=${SWARMSHOW_BIN_DIR:-}
if [[ -z $bin ]]; then
    for candidate in "$here/target/release" "$here/target/debug"; do
        if [[ -x $candidate/swarmshow-plant && -x $candidate/swarmshow-drone ]]; then
            bin=$candidate
            break
        fi
    done
fi
if [[ -z $bin || ! -x $bin/swarmshow-plant || ! -x $bin/swarmshow-drone ]]; then
    echo "launch.sh: swarmshow-plant/swarmshow-drone not found; run cargo build --release or set SWARMSHOW_BIN_DIR" >&2
    exit 2
fi
# Word splitting of the wrappers is intended ("taskset -c 0").
read -r -a plant_wrap <<<"${PLANT_WRAP:-}"
read -r -a drone_wrap <<<"${DRONE_WRAP:-}"

# (1) the run directory; --prepare prints the number of drones.
prepare=("$bin/swarmshow-plant" --prepare "$config" --dir "$dir")
if [[ $n != "-" ]]; then
    prepare+=(--drones "$n")
fi
drones=$("${prepare[@]}")

# (2) stale resources of an earlier, killed run of this id.
"$bin/swarmshow-plant" --cleanup --run "$run" 2>/dev/null || true

pids=()
stop() {
    trap - INT TERM
    echo "launch.sh: stopping ${#pids[@]} processes" >&2
    kill -TERM "${pids[@]}" 2>/dev/null || true
}
trap stop INT TERM

# (3) the plant, then (4) one process per drone; stderr lines carry the process name.
"${plant_wrap[@]}" "$bin/swarmshow-plant" --run "$run" --dir "$dir" \
    2> >(sed -u 's/^/[plant] /' >&2) &
pids+=($!)
for ((i = 0; i < drones; i++)); do
    "${drone_wrap[@]}" "$bin/swarmshow-drone" --run "$run" --drone "$i" --dir "$dir" \
        2> >(sed -u "s/^/[drone $i] /" >&2) &
    pids+=($!)
done
echo "launch.sh: run $run: plant pid ${pids[0]}, $drones drones, directory $dir" >&2

# (5) wait for everyone; the first failure decides the exit status.
status=0
for p in "${pids[@]}"; do
    wait "$p" || { s=$?; [[ $status -eq 0 ]] && status=$s; }
done
"$bin/swarmshow-plant" --cleanup --run "$run" 2>/dev/null || true
if [[ $status -eq 0 ]]; then
    hash=$(sed -n 's/.*"hash": *"\([0-9a-f]*\)".*/\1/p' "$dir/summary.json")
    echo "launch.sh: run $run done: hash $hash, summary $dir/summary.json" >&2
else
    echo "launch.sh: run $run failed (status $status)" >&2
fi
exit "$status"
