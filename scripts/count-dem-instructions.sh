#!/usr/bin/env bash
# Instructions per DEM step on the bench's settled bed, for one or more dem-node binaries,
# counted by valgrind's callgrind: a figure that a noisy VM does not move (its timings can
# vary 2x from one run to the next; the instruction count of the same steps does not).
#
# The bench scene (dem-node/scenes/bench_dump.toml: 10 000 beads of 3 mm, the LIGGGHTS
# scene) is run once, natively, by the first binary for 20 000 steps to a checkpoint (the
# settled bed of `dem-node bench --case bed`); then each binary resumes from it for the
# same STEPS steps under callgrind, on one thread. Prints, per binary: instructions per
# step, of which in the contact law (`contact::batch`), and a hash of the resumed run's
# CSV outputs, which must agree between binaries that claim the same bits.
#
# With --liggghts, LIGGGHTS 3.8 (Debian package `liggghts`) is counted the same way on its
# own settled bed of the same scene (../shared/bench/peers: its dump of 20 000 steps run
# natively, then STEPS steps of the bed under callgrind; the instructions of
# `Verlet::run`, the time loop), and each binary's ratio to it is printed.
#
# With --at S, the window starts at step S of the dump instead (1 <= S <= 20000; e.g. 1000
# while the block falls, 8000 at the impact): dem-node resumes from a checkpoint at step S
# (the same bits as the dump run straight through), LIGGGHTS from a `write_data` file of its
# own dump at step S, which holds no contact history: its window counts the same work, not
# the same bits.
#
# Instructions are not time: a change that trades instructions for cache misses or
# divisions can go either way. Use it to compare builds, and time them when the machine
# is quiet (scripts/bench-dem-vs-liggghts.sh, `dem-node bench`).
#
# Usage: scripts/count-dem-instructions.sh [--steps N] [--at S] [--liggghts] DEM_NODE_BINARY...
#   (default: target/release/dem-node, built first; N = 100). About 1 minute per binary
#   plus 40 s for the checkpoint (LIGGGHTS: 40 s more). Needs: valgrind (apt-get install -y
#   valgrind); for --liggghts also liggghts and python3.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
steps=100
at=20000
lig=0
while [ $# -gt 0 ]; do
  case "$1" in
    --steps) steps=$2; shift 2 ;;
    --at) at=$2; shift 2 ;;
    --liggghts) lig=1; shift ;;
    *) break ;;
  esac
done
command -v valgrind >/dev/null || { echo "valgrind not installed: apt-get install -y valgrind" >&2; exit 2; }
if [ $# -eq 0 ]; then
  (cd "$top" && cargo build --release -q -p dem-node)
  set -- "$top/target/release/dem-node"
fi
for b in "$@"; do [ -x "$b" ] || { echo "not an executable: $b" >&2; exit 2; }; done

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
dt=2.5662e-5
# The same scene text for the checkpoint and the resumed runs (a checkpoint is tied to its
# scene's text): AT steps (20 000: the settled bed), then STEPS more.
case "$at" in ''|*[!0-9]*) echo "--at takes a step number from 1 to 20000, not '$at'" >&2; exit 2 ;; esac
[ "$at" -ge 1 ] && [ "$at" -le 20000 ] || { echo "--at takes a step number from 1 to 20000, not $at" >&2; exit 2; }
duration=$(awk -v a="$at" -v s="$steps" -v dt=$dt 'BEGIN {printf "%.6f", (a + s + 0.5) * dt}')
sed "s/^duration = .*/duration = $duration/" "$top/dem-node/scenes/bench_dump.toml" > "$work/bed.toml"
every=$(awk -v a="$at" -v dt=$dt 'BEGIN {printf "%.6f", a * dt}')
echo "checkpoint at step $at of the dump ($1) ..." >&2
"$1" run "$work/bed.toml" --out "$work/base" --threads 1 --quiet --checkpoint-every "$every" >/dev/null
ckpt=$(find "$work/base/checkpoints" -name dem.ckpt | sort | head -1)
[ -n "$ckpt" ] || { echo "no checkpoint written in $work/base" >&2; exit 1; }

lig_step=0
if [ $lig = 1 ]; then
  command -v liggghts >/dev/null || { echo "liggghts not installed: apt-get install -y liggghts openmpi-bin" >&2; exit 2; }
  peers="$top/../shared/bench/peers"
  [ -f "$peers/in.liggghts_dump" ] || { echo "no LIGGGHTS inputs in $peers" >&2; exit 2; }
  mkdir "$work/lig"
  cp "$peers"/in.liggghts_dump "$peers"/gen_block.py "$work/lig/"
  echo "LIGGGHTS: its dump to step $at ..." >&2
  (
    cd "$work/lig"
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    python3 gen_block.py 10000 block10k >/dev/null
    liggghts -in in.liggghts_dump -log none -var DATA block10k.data -var E 1e7 -var DT $dt \
      -var NSTEPS "$at" -var PX 1 -var WRITE bed10k_soft.data -var DOWRITE 1 >dump.log
    valgrind --tool=callgrind --toggle-collect='LAMMPS_NS::Verlet::run*' --callgrind-out-file=cg \
      liggghts -in in.liggghts_dump -log none -var DATA bed10k_soft.data -var E 1e7 -var DT $dt -var NSTEPS "$steps" -var PX 1 >bed.log 2>&1
  )
  lig_ann=$(callgrind_annotate --inclusive=yes "$work/lig/cg" 2>/dev/null)
  run=$({ grep -m1 "PROGRAM TOTALS" <<<"$lig_ann" || true; } | awk '{gsub(",", "", $1); print $1}')
  [ "${run:-0}" -gt 0 ] || { echo "no count of LIGGGHTS' Verlet::run in $work/lig/cg" >&2; exit 1; }
  lig_step=$((run / steps))
fi

printf "%-40s | %14s | %14s | %s\n" "binary" "instr/step" "law instr/step" "outputs"
if [ $lig = 1 ]; then
  printf "%-40s | %14d | %14s | %s\n" "LIGGGHTS 3.8 (Verlet::run)" $lig_step "-" "its own dump, steps $at + $steps"
fi
k=0
for b in "$@"; do
  k=$((k + 1))
  out="$work/run$k"
  cp -r "$work/base" "$out"
  valgrind --tool=callgrind --toggle-collect='dem_node::world::DemWorld::step' \
    --callgrind-out-file="$work/cg$k" "$b" run "$work/bed.toml" \
    --threads 1 --out "$out" --quiet --restart "$ckpt" >"$work/log$k" 2>&1 \
    || { echo "the resumed run of $b failed: see below" >&2; tail -5 "$work/log$k" >&2; exit 1; }
  f="$work/cg$k"
  # Calls of DemWorld::step (callgrind names a function by number after its first mention).
  id=$(grep -m1 -E "^c?fn=\([0-9]+\) dem_node::world::DemWorld::step$" "$f" | sed -E 's/^c?fn=\(([0-9]+)\).*/\1/')
  n=$(awk -v id="cfn=($id)" '$1 == id {getline; split($1, a, "="); s += a[2]} END {print s + 0}' "$f")
  ann=$(callgrind_annotate --inclusive=yes "$f" 2>/dev/null)
  incl() { { grep -m1 "$1 \[" <<<"$ann" || true; } | awk '{gsub(",", "", $1); print $1}'; }
  # Everything run while a step is on the stack (--toggle-collect): the inclusive count of
  # the function `step` alone misses the code inlined from it into rayon's closures.
  total=$({ grep -m1 "PROGRAM TOTALS" <<<"$ann" || true; } | awk '{gsub(",", "", $1); print $1}')
  # The law's AVX entry (hosts without AVX run `evaluate_touching_any`, inlined: no count).
  law=$(incl "dem_node::contact::batch::evaluate_touching_avx")
  hash=$(cd "$out" && find . -name "*.csv" | sort | xargs sha256sum | sha256sum | cut -c1-8)
  [ "$n" -gt 0 ] || { echo "no steps counted for $b" >&2; exit 1; }
  printf "%-40s | %14d | %14d | %s (%d steps)\n" "$b" $((total / n)) $((${law:-0} / n)) "$hash" "$n"
  if [ $lig = 1 ]; then
    awk -v l=$lig_step -v d=$((total / n)) 'BEGIN {printf "%-40s   LIGGGHTS / this: %.2f (instructions per step)\n", "", l / d}'
  fi
done
