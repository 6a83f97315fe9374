#!/usr/bin/env bash
# Build the fluid node's FMI 3.0 co-simulation FMU for one scene (its [fluid] table).
# Usage: scripts/build-fluid-fmu.sh [SCENE] [OUT]
#   default: launch/scenes/bead_settling.toml -> target/fmu/PlungeFluid.fmu
set -euo pipefail
cd "$(dirname "$0")/.."
scene="${1:-launch/scenes/bead_settling.toml}"
out="${2:-target/fmu/PlungeFluid.fmu}"
# fluid-fmu alone, so that fluid-node's default `zenoh` feature is not unified in.
cargo build --release -p fluid-fmu
"${CARGO_TARGET_DIR:-target}/release/package-fluid-fmu" --scene "$scene" --out "$out"
