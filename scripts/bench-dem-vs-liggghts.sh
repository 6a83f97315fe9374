#!/usr/bin/env bash
# Side-by-side DEM benchmark: LIGGGHTS 3.8 (Debian package `liggghts`) and `dem-node bench`
# on the same machine, in one run, on the scene of ../shared/bench/peers (10 000 glass beads
# d = 3 mm dumped into a 6 x 6 x 30 cm box; soft E = 1e7 Pa, dt = 2.5662e-5 s).
#
# Cases: the dumped block (20 000 steps: fall, impact, settling) and the settled bed
# (5 000 steps after the dump), each on 1 and 2 cores, ROUNDS times (default 3), the codes
# interleaved. Prints each code's best particle-steps/s and the ratio dem-node / LIGGGHTS,
# the spread of the rounds, then each code's 2-core / 1-core ratio. Takes about 3 to 5
# minutes per round on 2 cores.
#
# Usage: [ROUNDS=3] scripts/bench-dem-vs-liggghts.sh [PEERS_DIR]   (default ../shared/bench/peers)
# Needs: liggghts + openmpi-bin (apt-get install -y liggghts openmpi-bin), python3.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
peers=${1:-$top/../shared/bench/peers}
[ -f "$peers/in.liggghts_dump" ] || { echo "no LIGGGHTS inputs in $peers" >&2; exit 2; }
command -v liggghts >/dev/null || { echo "liggghts not installed: apt-get install -y liggghts openmpi-bin" >&2; exit 2; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$peers"/in.liggghts_dump "$peers"/gen_block.py "$work"/
(cd "$top" && cargo build --release -q -p dem-node)
dem="$top/target/release/dem-node"
cd "$work"
python3 gen_block.py 10000 block10k >/dev/null

DT=2.5662e-05
lig_rate() { # log -> particle-steps/s from "Loop time of T on P procs for S steps with N atoms"
  awk '/^Loop time of/ {t=$4; s=$9; n=$12} END {if (t>0) printf "%.0f", n*s/t; else print "nan"}' "$1"
}
dem_rate() { awk -F': ' '/^particle-steps\/s/ {print $2}' "$1"; }

# Each case runs ROUNDS times, the two codes interleaved (LIGGGHTS, dem-node, LIGGGHTS, …),
# and each code's fastest round counts: this VM's host slows whole runs by up to 2× at
# random (the same binary gave 4.8e6 to 9.7e6 particle-steps/s on the bed in one hour), and
# a slowed run says nothing about the code. The spread (slowest / fastest round) is shown.
rounds=${ROUNDS:-3}
best() { sort -g | tail -1; }
spread() { sort -g | awk 'NR==1 {lo=$1} {hi=$1} END {if (lo>0) printf "%.2f", hi/lo; else print "nan"}'; }
run_case() { # name cores liggghts-args... ; writes lig_<name><cores>.log, dem_<name><cores>.log
  local name=$1 cores=$2; shift 2
  local lig=() ours=()
  for r in $(seq "$rounds"); do
    if [ "$cores" = 1 ]; then
      liggghts -in in.liggghts_dump -log none "$@" -var PX 1 > "lig_${name}1_$r.log"
    else
      mpirun -np 2 --oversubscribe liggghts -in in.liggghts_dump -log none "$@" -var PX 2 \
        > "lig_${name}2_$r.log"
    fi
    "$dem" bench --threads "$cores" --case "$name" --steps "$steps" > "dem_${name}${cores}_$r.log" 2>&1
    lig+=("$(lig_rate "lig_${name}${cores}_$r.log")")
    ours+=("$(dem_rate "dem_${name}${cores}_$r.log")")
  done
  printf '%s\n' "${lig[@]}" | best > "lig_${name}${cores}.rate"
  printf '%s\n' "${ours[@]}" | best > "dem_${name}${cores}.rate"
  printf '%s\n' "${lig[@]}" | spread > "lig_${name}${cores}.spread"
  printf '%s\n' "${ours[@]}" | spread > "dem_${name}${cores}.spread"
  cp "dem_${name}${cores}_1.log" "dem_${name}${cores}.log"
}

# The settled bed for the bed case: the dump, 1 core, written at its end.
liggghts -in in.liggghts_dump -log none -var DATA block10k.data -var E 1e7 -var DT $DT \
  -var NSTEPS 20000 -var PX 1 -var WRITE bed10k_soft.data -var DOWRITE 1 > lig_dump1_0.log
steps=20000
run_case dump 1 -var DATA block10k.data -var E 1e7 -var DT $DT -var NSTEPS 20000
run_case dump 2 -var DATA block10k.data -var E 1e7 -var DT $DT -var NSTEPS 20000
steps=5000
run_case bed 1 -var DATA bed10k_soft.data -var E 1e7 -var DT $DT -var NSTEPS 5000
run_case bed 2 -var DATA bed10k_soft.data -var E 1e7 -var DT $DT -var NSTEPS 5000

echo "best of $rounds interleaved rounds per code (spread: slowest / fastest round)"
echo
echo "case                 | cores | LIGGGHTS p-steps/s | dem-node p-steps/s | ratio | spread L / d"
echo "---------------------|-------|--------------------|--------------------|-------|-------------"
row() {
  printf "%-20s | %5s | %18.3e | %18.3e | %5.2f | %s / %s\n" "$1" "$2" "$3" "$4" \
    "$(awk -v a="$4" -v b="$3" 'BEGIN{print a/b}')" "$5" "$6"
}
for c in "dump dumped block 10k" "bed settled bed 10k"; do
  set -- $c
  for cores in 1 2; do
    row "${*:2}" "$cores" "$(cat "lig_$1$cores.rate")" "$(cat "dem_$1$cores.rate")" \
      "$(cat "lig_$1$cores.spread")" "$(cat "dem_$1$cores.spread")"
  done
done

echo
echo "second core (2 cores / 1 core, each code against itself):"
for c in dump bed; do
  printf "  %-4s LIGGGHTS %.2f, dem-node %.2f\n" "$c" \
    "$(awk -v a="$(cat lig_${c}2.rate)" -v b="$(cat lig_${c}1.rate)" 'BEGIN{print a/b}')" \
    "$(awk -v a="$(cat dem_${c}2.rate)" -v b="$(cat dem_${c}1.rate)" 'BEGIN{print a/b}')"
done

echo
echo "same physics check (end of the 1-core dump):"
echo "  LIGGGHTS: $(awk '/^ *20000 /{print "KE " $3 " J, contacts " $4 ", top " $5 " m"}' lig_dump1_1.log)"
echo "  dem-node: $(grep -E 'kinetic energy at end|contacts at end|top at end' dem_dump1.log | tr '\n' ' ')"
