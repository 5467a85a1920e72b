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
#   HOSTS, HOST        a multi-host run (docs/multi-host.md; a build with
#                      `--features multi-host`): HOSTS is the hosts file, HOST this
#                      host's index in it. HOST=0 prepares RUN_DIR (with a copy of
#                      HOSTS), starts the plant and host 0's drones, and prints what to
#                      run on the other hosts. HOST=h >= 1 runs this host's agent on a
#                      copy of host 0's RUN_DIR (same SWARMSHOW_RUN_ID; CONFIG and N are
#                      not used there, give "-"): it starts the host's drones itself.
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
hosts=${HOSTS:-}
host=${HOST:-0}
if [[ -n $hosts && $host != 0 ]]; then
    # Host h >= 1: its agent starts and supervises the host's drones.
    if [[ ! -f $dir/hosts.toml ]]; then
        echo "launch.sh: $dir/hosts.toml not found: copy host 0's run directory here first" >&2
        exit 2
    fi
    echo "launch.sh: run $run: host $host's agent on $dir" >&2
    exec "$bin/swarmshow" host-agent --run "$run" --host "$host" --dir "$dir"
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
ids=$(seq 0 $((drones - 1)))
plant_hosts=()
if [[ -n $hosts ]]; then
    # Host 0 of a multi-host run: the run directory carries the hosts file, and only
    # host 0's drones start here.
    cp "$hosts" "$dir/hosts.toml"
    "$bin/swarmshow" hosts "$dir" >&2
    ids=$("$bin/swarmshow" hosts "$dir" --host 0)
    plant_hosts=(--hosts)
fi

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
"${plant_wrap[@]}" "$bin/swarmshow-plant" --run "$run" --dir "$dir" "${plant_hosts[@]}" \
    2> >(sed -u 's/^/[plant] /' >&2) &
pids+=($!)
for i in $ids; do
    "${drone_wrap[@]}" "$bin/swarmshow-drone" --run "$run" --drone "$i" --dir "$dir" \
        2> >(sed -u "s/^/[drone $i] /" >&2) &
    pids+=($!)
done
echo "launch.sh: run $run: plant pid ${pids[0]}, $((${#pids[@]} - 1)) of its $drones drones here, directory $dir" >&2
if [[ -n $hosts ]]; then
    echo "launch.sh: now copy $dir to every other host and run there, for each host h:" >&2
    echo "  SWARMSHOW_RUN_ID=$run HOSTS=$hosts HOST=h scripts/launch.sh - - $dir" >&2
fi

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
