#!/bin/bash
# Issue 15 item 3: plungeFoam (OpenFOAM v1912 as the fluid participant, docs/openfoam.md)
# paired over real Zenoh with dem-node couple, against fluid-node and VALIDATION.md:
#   P1  one 3 mm bead: late settling speed within 1 % of the same scene with fluid-node;
#   wet dump (the README's main job, 0.5 s): centroid and front depth, settling speed and
#       spread within 5 % of fluid-node;
#   P2  the fluidised bed (semi-implicit drag): fixed-bed dp within 3 % of Ergun cell by cell;
#   plunge protocol conform --role fluid: every rule of the fluid role (scripts/openfoam-conform.sh).
# Every pair runs keyed (a fresh run key in PLUNGE_RUN_KEY). Needs a release build of the
# workspace; builds plungeFoam with scripts/openfoam-build.sh. In CI (.ci/run, ~5 min).
# usage: scripts/check-openfoam.sh [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/target/openfoam/check}"
rel="$root/target/release"
"$root/scripts/openfoam-build.sh" > /dev/null
rm -rf "$out"
mkdir -p "$out"

# pair NAME SCENE: plungeFoam and dem-node couple, keyed (scripts/run-openfoam-pair.sh).
pair() {
    "$root/scripts/run-openfoam-pair.sh" "$2" "$out/$1" "foam-$1"
}
reference() {
    local t0=$SECONDS
    "$rel/plunge" run "$2" --out "$out/$1/fluid-node" --quiet > "$out/$1/fluid-node.log" 2>&1
    echo "  $1 with fluid-node: $((SECONDS - t0)) s wall"
}

scenes="$root/launch/scenes"
sed 's/^duration = 1.0$/duration = 0.5/' "$scenes/wet_dump.toml" > "$out/wet_dump_0.5s.toml"
grep -q '^duration = 0.5$' "$out/wet_dump_0.5s.toml"

ok=0
pair bead "$scenes/bead_settling.toml"
reference bead "$scenes/bead_settling.toml"
python3 "$root/scripts/openfoam_compare.py" bead "$out/bead/dem" "$out/bead/fluid-node/dem" || ok=1
pair wet_dump "$out/wet_dump_0.5s.toml"
reference wet_dump "$out/wet_dump_0.5s.toml"
python3 "$root/scripts/openfoam_compare.py" cloud "$out/wet_dump/dem" "$out/wet_dump/fluid-node/dem" || ok=1
pair bed "$scenes/fluidised_bed.toml"
python3 "$root/scripts/openfoam_compare.py" p2 "$out/bed/case" "$out/bed/dem" || ok=1
"$root/scripts/openfoam-conform.sh" "$out/conform" | tail -1 || ok=1
[ $ok = 0 ] && echo "check-openfoam: all checks passed" || echo "check-openfoam: a check failed" >&2
exit $ok
