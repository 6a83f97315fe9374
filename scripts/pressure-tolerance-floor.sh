#!/usr/bin/env bash
# Decision 68: what the pressure solve's tolerance costs and changes on the paper box.
# Runs launch/scenes/paper/box30_v16.2.toml with fluid.pressure_tolerance = 1e-9 (the default,
# the reference), 1e-6, 1e-10 (tighter: the chaos floor of the contacts), in
# that order and then again (alternated, against the machine's drift), and prints per run
# the wall time, the pressure stage, the iterations per step and the continuity error, then
# each run's cloud metrics against the 1e-9 run's (scripts/compare_metrics.py).
#
#   scripts/pressure-tolerance-floor.sh [WORKDIR]     (about 6 runs of 15-25 s here)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-$(mktemp -d)}"
mkdir -p "$work"
bin="${CARGO_TARGET_DIR:-target}/release"
cargo build --release -p plunge-launch -p dem-node -p fluid-node >/dev/null
scene=launch/scenes/paper/box30_v16.2.toml
for tol in 1e-9 1e-6 1e-10; do
  sed "/^\[fluid\]/a pressure_tolerance = $tol" "$scene" >"$work/box30_$tol.toml"
done
for pass in 1 2; do
  for tol in 1e-9 1e-6 1e-10; do
    out="$work/run_${tol}_$pass"
    rm -rf "$out"
    start=$(date +%s%N)
    "$bin"/plunge run "$work/box30_$tol.toml" --out "$out" --quiet >/dev/null
    wall_ms=$((($(date +%s%N) - start) / 1000000))
    its=$(awk -F, 'NR > 1 {s += $4; n++} END {printf "%.2f", s / n}' "$out/fluid/exchange.csv")
    printf 'tolerance %-6s pass %s: wall %d.%02d s, %s, %s iterations per step, %s\n' \
      "$tol" "$pass" $((wall_ms / 1000)) $((wall_ms % 1000 / 10)) "$(grep -o 'pressure [0-9.]* s' "$out/launch.log")" "$its" \
      "$(grep -o 'max continuity error.*' "$out/launch.log")"
  done
done
python3 scripts/compare_metrics.py "$work/run_1e-9_1/dem/metrics.csv" \
  "$work/run_1e-10_1/dem/metrics.csv" "$work/run_1e-6_1/dem/metrics.csv" \
  "$work/run_1e-9_2/dem/metrics.csv"
