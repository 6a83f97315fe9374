#!/usr/bin/env bash
# Side-by-side DEM benchmark: LIGGGHTS 3.8 (Debian package `liggghts`) and `dem-node bench`
# on the same machine, in one run, on the scene of ../shared/bench/peers (10 000 glass beads
# d = 3 mm dumped into a 6 x 6 x 30 cm box; soft E = 1e7 Pa, dt = 2.5662e-5 s).
#
# Cases: the dumped block (20 000 steps: fall, impact, settling) and the settled bed
# (5 000 steps after the dump), each on 1 and 2 cores. Prints particle-steps/s of both
# codes and the ratio dem-node / LIGGGHTS, then each code's 2-core / 1-core ratio. Takes
# about 3 to 5 minutes on 2 cores.
#
# Usage: scripts/bench-dem-vs-liggghts.sh [PEERS_DIR]   (default ../shared/bench/peers)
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

echo "case                 | cores | LIGGGHTS p-steps/s | dem-node p-steps/s | ratio"
echo "---------------------|-------|--------------------|--------------------|------"
row() { printf "%-20s | %5s | %18.3e | %18.3e | %5.2f\n" "$1" "$2" "$3" "$4" "$(awk -v a="$4" -v b="$3" 'BEGIN{print a/b}')"; }

# Dumped block, 1 core (also writes the settled bed for the bed case).
liggghts -in in.liggghts_dump -log none -var DATA block10k.data -var E 1e7 -var DT $DT \
  -var NSTEPS 20000 -var PX 1 -var WRITE bed10k_soft.data -var DOWRITE 1 > lig_dump1.log
"$dem" bench --threads 1 --case dump --steps 20000 > dem_dump1.log 2>&1
row "dumped block 10k" 1 "$(lig_rate lig_dump1.log)" "$(dem_rate dem_dump1.log)"

mpirun -np 2 --oversubscribe liggghts -in in.liggghts_dump -log none -var DATA block10k.data \
  -var E 1e7 -var DT $DT -var NSTEPS 20000 -var PX 2 > lig_dump2.log
"$dem" bench --threads 2 --case dump --steps 20000 > dem_dump2.log 2>&1
row "dumped block 10k" 2 "$(lig_rate lig_dump2.log)" "$(dem_rate dem_dump2.log)"

liggghts -in in.liggghts_dump -log none -var DATA bed10k_soft.data -var E 1e7 -var DT $DT \
  -var NSTEPS 5000 -var PX 1 > lig_bed1.log
"$dem" bench --threads 1 --case bed --steps 5000 > dem_bed1.log 2>&1
row "settled bed 10k" 1 "$(lig_rate lig_bed1.log)" "$(dem_rate dem_bed1.log)"

mpirun -np 2 --oversubscribe liggghts -in in.liggghts_dump -log none -var DATA bed10k_soft.data \
  -var E 1e7 -var DT $DT -var NSTEPS 5000 -var PX 2 > lig_bed2.log
"$dem" bench --threads 2 --case bed --steps 5000 > dem_bed2.log 2>&1
row "settled bed 10k" 2 "$(lig_rate lig_bed2.log)" "$(dem_rate dem_bed2.log)"

echo
echo "second core (2 cores / 1 core, each code against itself):"
for c in dump bed; do
  printf "  %-4s LIGGGHTS %.2f, dem-node %.2f\n" "$c" \
    "$(awk -v a="$(lig_rate lig_${c}2.log)" -v b="$(lig_rate lig_${c}1.log)" 'BEGIN{print a/b}')" \
    "$(awk -v a="$(dem_rate dem_${c}2.log)" -v b="$(dem_rate dem_${c}1.log)" 'BEGIN{print a/b}')"
done

echo
echo "same physics check (end of the 1-core dump):"
echo "  LIGGGHTS: $(awk '/^ *20000 /{print "KE " $3 " J, contacts " $4 ", top " $5 " m"}' lig_dump1.log)"
echo "  dem-node: $(grep -E 'kinetic energy at end|contacts at end|top at end' dem_dump1.log | tr '\n' ' ')"
