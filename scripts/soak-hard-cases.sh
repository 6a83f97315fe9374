#!/usr/bin/env bash
# Soak of the coupled hard cases (issue 11, docs/hard-cases.md): each hard case for 5 s of
# simulated time (the dense bed also with the semi-implicit exchange, without the
# pressure-gradient force and with upwind advection, and for 10 s: the acceptance case), and
# the 3 cm box of the paper on its fine grid (0.45 cm cells, 40 x 40 x 66) to its end.
# Prints one Markdown row per run (scripts/hard_case_report.py) and exits 1 if any bound
# fails. About 25 minutes on 2 cores; not part of CI (the CI versions are shorter and assert
# the same bounds: tests/tests/hard_cases_coupled.rs).
#
#   scripts/soak-hard-cases.sh [OUT_DIR]        (default runs/soak)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/soak}
mkdir -p "$out"
cargo build --release --workspace >&2
bin="${CARGO_TARGET_DIR:-target}/release"
fail=0

# variant NAME SCENE DURATION SED_SCRIPT V0 DIAMETER HEIGHT
variant() {
  local name=$1 scene=$2 duration=$3 edit=$4 v0=$5 d=$6 height=$7
  local file="$out/$name.toml"
  sed -e "s/^duration = .*/duration = $duration/" -e "$edit" "$scene" >"$file"
  local t0=$SECONDS
  if ! "$bin"/plunge run "$file" --out "$out/$name" --quiet >"$out/$name.stdout" 2>"$out/$name.stderr"; then
    echo "| $name | run failed: $(tail -1 "$out/$name.stderr") |"
    fail=1
    return
  fi
  scripts/hard_case_report.py "$out/$name" "$name ($((SECONDS - t0)) s wall)" "$v0" "$d" "$height" || fail=1
}

echo "| case | reached | energy rise / released | peak water / bound | particles kept | non-finite | water KE growth, last half | most fluid sub-steps | particle KE / released at end | water KE / released at end | bounds |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
hard=launch/scenes/hard
variant dense_bed_10s $hard/dense_bed.toml 10.0 "" 0 0.003 0.096
variant dense_bed_semi_implicit $hard/dense_bed.toml 5.0 's/^\[coupling\]$/[coupling]\nmomentum = "semi_implicit"/' 0 0.003 0.096
variant dense_bed_no_pressure_gradient $hard/dense_bed.toml 5.0 's/^\[coupling\]$/[coupling]\npressure_gradient = false/' 0 0.003 0.096
variant dense_bed_upwind $hard/dense_bed.toml 5.0 's/^\[fluid\]$/[fluid]\nadvection = "upwind"/' 0 0.003 0.096
variant full_cells $hard/full_cells.toml 5.0 "" 0 0.003 0.096
variant stiff_glass $hard/stiff_glass.toml 5.0 "" 2.0 0.003 0.096
variant box30_fine launch/scenes/paper/box30_v16.2.toml 0.8 's/^cells = \[24, 24, 40\]/cells = [40, 40, 66]/' 0 0.003 0.3
exit $fail
