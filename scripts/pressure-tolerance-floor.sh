#!/usr/bin/env bash
# Decisions 68-69: what the pressure solve's tolerance and first guess cost and change on
# the paper box. Runs launch/scenes/paper/box30_v16.2.toml with
#   1e-9 from the previous phi (round 1's solve, the reference),
#   1e-6 from the previous phi,
#   1e-10 from the previous phi (tighter: the chaos floor of the contacts),
#   1e-6 from the extrapolated guess (the default since protocol 0.7's ledger),
# in that order and then again (alternated, against the machine's drift), and prints per
# run the wall time, the pressure stage, the iterations per step and the continuity error,
# then each run's cloud metrics against the 1e-9 run's (scripts/compare_metrics.py).
#
#   scripts/pressure-tolerance-floor.sh [WORKDIR]     (8 runs of 15-25 s here)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-$(mktemp -d)}"
mkdir -p "$work"
bin="${CARGO_TARGET_DIR:-target}/release"
cargo build --release -p plunge-launch -p dem-node -p fluid-node >/dev/null
scene=launch/scenes/paper/box30_v16.2.toml
cases="1e-9:previous 1e-6:previous 1e-10:previous 1e-6:extrapolated"
for c in $cases; do
  tol=${c%%:*} guess=${c##*:}
  sed "/^\[fluid\]/a pressure_tolerance = $tol\npressure_guess = \"$guess\"" "$scene" >"$work/box30_${tol}_$guess.toml"
done
for pass in 1 2; do
  for c in $cases; do
    tol=${c%%:*} guess=${c##*:}
    out="$work/run_${tol}_${guess}_$pass"
    rm -rf "$out"
    start=$(date +%s%N)
    "$bin"/plunge run "$work/box30_${tol}_$guess.toml" --out "$out" --quiet >/dev/null
    wall_ms=$((($(date +%s%N) - start) / 1000000))
    its=$(awk -F, 'NR > 1 {s += $4; n++} END {printf "%.2f", s / n}' "$out/fluid/exchange.csv")
    printf '%-6s from %-12s pass %s: wall %d.%02d s, %s, %s iterations per step, %s\n' \
      "$tol" "$guess" "$pass" $((wall_ms / 1000)) $((wall_ms % 1000 / 10)) "$(grep -o 'pressure [0-9.]* s' "$out/launch.log")" "$its" \
      "$(grep -o 'max continuity error.*' "$out/launch.log")"
  done
done
python3 scripts/compare_metrics.py "$work/run_1e-9_previous_1/dem/metrics.csv" \
  "$work/run_1e-10_previous_1/dem/metrics.csv" "$work/run_1e-6_previous_1/dem/metrics.csv" \
  "$work/run_1e-6_extrapolated_1/dem/metrics.csv" "$work/run_1e-6_extrapolated_2/dem/metrics.csv" \
  "$work/run_1e-9_previous_2/dem/metrics.csv"
