#!/usr/bin/env bash
# Build the DEM node's FMI 3.0 co-simulation FMU for one scene.
# Usage: scripts/build-fmu.sh [SCENE] [OUT]
#   default: launch/scenes/bead_settling.toml -> target/fmu/PlungeDEM.fmu
set -euo pipefail
cd "$(dirname "$0")/.."
scene="${1:-launch/scenes/bead_settling.toml}"
out="${2:-target/fmu/PlungeDEM.fmu}"
cargo build --release -p dem-fmu -p dem-node
"${CARGO_TARGET_DIR:-target}/release/package-fmu" --scene "$scene" --out "$out"
