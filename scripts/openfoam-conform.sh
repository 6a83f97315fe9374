#!/bin/bash
# plungeFoam through `plunge protocol conform --role fluid`: every rule of docs/protocol.md
# for the fluid role, keyed, one fresh copy of a meshed case of the suite's scene per case.
# usage: scripts/openfoam-conform.sh [OUT_DIR]        (in CI via scripts/check-openfoam.sh)
#        scripts/openfoam-conform.sh --participant CASE OUT ENDPOINT RUN_ID   (what the suite starts)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
export WM_PROJECT_DIR=/usr/share/openfoam WM_PROJECT=OpenFOAM WM_PROJECT_VERSION=v1912
if [ "${1:-}" = "--participant" ]; then
    mkdir -p "$3"
    cp -r "$2" "$3/case"
    # The suite keeps stderr (participant.log); OpenFOAM's log goes beside the case.
    exec "$root/target/openfoam/bin/plungeFoam" -case "$3/case" -connect "$4" -runId "$5" > "$3/log.plungeFoam"
fi
out="${1:-$root/target/openfoam/conform}"
rel="$root/target/release"
"$root/scripts/openfoam-build.sh" > /dev/null
rm -rf "$out"
mkdir -p "$out"
scene="$root/launch/scenes/conform.toml"
"$rel/plunge" foam-case "$scene" --out "$out/case" > /dev/null
blockMesh -case "$out/case" > "$out/case/log.blockMesh" 2>&1
"$rel/plunge" protocol conform --role fluid --scene "$scene" --out "$out/cases" \
    --command "$root/scripts/openfoam-conform.sh --participant $out/case {out} {endpoint} {run_id}" \
    --markdown "$out/conform.md"
