#!/usr/bin/env bash
# Build the DEM node's FMI 3.0 co-simulation FMU for one scene.
# Usage: scripts/build-fmu.sh [SCENE] [OUT]
#   default: launch/scenes/bead_settling.toml -> target/fmu/PlungeDEM.fmu
set -euo pipefail
cd "$(dirname "$0")/.."
scene="${1:-launch/scenes/bead_settling.toml}"
out="${2:-target/fmu/PlungeDEM.fmu}"
# dem-fmu alone: built together with dem-node, Cargo would unify dem-node's default
# `zenoh` feature into the FMU (decision 10: the FMU carries no transport).
cargo build --release -p dem-fmu
"${CARGO_TARGET_DIR:-target}/release/package-fmu" --scene "$scene" --out "$out"
