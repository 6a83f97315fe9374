#!/bin/bash
# Which split of the two cores between the nodes wins on a coupled scene (issue 17): the
# scene run by hand as `plunge run` runs it (dem-node couple + fluid-node couple over
# loopback, keyed), once per (DEM threads, fluid threads) in {1,2}², fastest of REPEAT.
# Prints one row per split: wall time, and each node's compute and waiting time.
# usage: scripts/bench-thread-split.sh SCENE [REPEAT]   (needs cargo build --release --workspace)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
scene=${1:?usage: bench-thread-split.sh SCENE [REPEAT]}
repeat=${2:-1}
rel="$root/target/release"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export PLUNGE_RUN_KEY=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
echo "| DEM threads | fluid threads | wall (s) | DEM waits for the fluid (s) | fluid waits for the DEM (s) |"
echo "|---|---|---|---|---|"
for dt in 1 2; do
  for ft in 1 2; do
    best=""
    for r in $(seq "$repeat"); do
      port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
      id="split-$dt-$ft-$r"
      t0=$(date +%s.%N)
      "$rel/fluid-node" couple "$scene" --out "$out/$id/fluid" --run-id "$id" --listen "tcp/127.0.0.1:$port" --threads "$ft" 2> "$out/$id.fluid.log" &
      fpid=$!
      "$rel/dem-node" couple "$scene" --out "$out/$id/dem" --run-id "$id" --connect "tcp/127.0.0.1:$port" --threads "$dt" 2> "$out/$id.dem.log"
      wait $fpid
      wall=$(python3 -c "import time; print(f'{time.time() - $t0:.2f}')")
      dw=$(grep -o 'waiting for the fluid [0-9.]* s' "$out/$id/dem/run.log" | grep -o '[0-9.]*' | head -1)
      fw=$(grep -o 'waiting for the DEM [0-9.]* s' "$out/$id.fluid.log" | grep -o '[0-9.]*' | head -1)
      if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if $wall < ${best%% *} else 1)"; then best="$wall $dw $fw"; fi
    done
    set -- $best
    echo "| $dt | $ft | $1 | $2 | $3 |"
  done
done
