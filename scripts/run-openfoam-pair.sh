#!/bin/bash
# Run a coupled scene with OpenFOAM as the fluid: plungeFoam (docs/openfoam.md) listening on
# a free loopback port, dem-node couple connecting, keyed by a fresh run key.
#   OUT/case   the OpenFOAM case (plunge foam-case + blockMesh; its time folders, case.foam
#              for ParaView, log.plungeFoam)
#   OUT/dem    the DEM node's outputs, as under `plunge run`
# usage: scripts/run-openfoam-pair.sh SCENE OUT [RUN_ID]
# Needs a release build of the workspace (cargo build --release --workspace) and builds
# plungeFoam on first use (scripts/openfoam-build.sh; Debian's openfoam package installed).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
scene=${1:?usage: run-openfoam-pair.sh SCENE OUT [RUN_ID]}
out=${2:?usage: run-openfoam-pair.sh SCENE OUT [RUN_ID]}
id=${3:-foam-$$}
rel="$root/target/release"
foam="$("$root/scripts/openfoam-build.sh")"
# Debian's binaries find etc/controlDict here (its etc/bashrc cannot be sourced).
export WM_PROJECT_DIR=/usr/share/openfoam WM_PROJECT=OpenFOAM WM_PROJECT_VERSION=v1912
rm -rf "$out/case" "$out/dem"
mkdir -p "$out"
"$rel/plunge" foam-case "$scene" --out "$out/case" > /dev/null
blockMesh -case "$out/case" > "$out/case/log.blockMesh" 2>&1 \
    || { tail -20 "$out/case/log.blockMesh" >&2; exit 1; }
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
ep="tcp/127.0.0.1:$port"
PLUNGE_RUN_KEY=${PLUNGE_RUN_KEY:-$(python3 -c 'import secrets; print(secrets.token_hex(32))')}
export PLUNGE_RUN_KEY
"$foam" -case "$out/case" -listen "$ep" -runId "$id" > "$out/case/log.plungeFoam" 2>&1 &
fpid=$!
trap 'kill $fpid 2>/dev/null || true' EXIT
t0=$SECONDS
if ! "$rel/dem-node" couple "$scene" --out "$out/dem" --run-id "$id" --connect "$ep" > "$out/dem.log" 2>&1; then
    tail -5 "$out/dem.log" >&2
    echo "run-openfoam-pair: dem-node failed (its log: $out/dem.log; plungeFoam's: $out/case/log.plungeFoam)" >&2
    exit 1
fi
if ! wait $fpid; then
    tail -20 "$out/case/log.plungeFoam" >&2
    echo "run-openfoam-pair: plungeFoam failed (its log: $out/case/log.plungeFoam)" >&2
    exit 1
fi
trap - EXIT
echo "run-openfoam-pair: $(basename "$scene") with OpenFOAM in $((SECONDS - t0)) s wall; $(grep '^plungeFoam: .* coupling steps (' "$out/case/log.plungeFoam" | sed 's/^plungeFoam: //')"
