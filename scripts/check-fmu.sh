#!/usr/bin/env bash
# Build the FMUs and check them with FMPy (pinned). The DEM FMU: validation, layout, symbols,
# flags, a dry dump equal to dem-node's own run, FMU state, bad calls, and the example master
# (a bead's terminal velocity in a prescribed upward flow, VALIDATION.md P1). The fluid FMU
# and the pair: fmu/pair_master.py steps the two FMUs against each other and must reproduce
# `plunge run` of the bead scene (serial and parallel) and of the wet dump to 0.5 s.
# Usage: scripts/check-fmu.sh   (creates .venv-fmi on first use)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build-fmu.sh launch/scenes/bead_settling.toml target/fmu/PlungeDEM.fmu
# Decision 10: the FMU carries no transport (it was 92 MB with zenoh unified in, 22 MB without).
so="${CARGO_TARGET_DIR:-target}/release/libdem_fmu.so"
if strings "$so" | grep -q 'zenoh'; then
  echo "FAIL $so links zenoh (build dem-fmu alone: scripts/build-fmu.sh)"; exit 1
fi
# Decision 42: nor the protobuf codec (prost is made only at the node binaries' edge).
if strings "$so" | grep -q 'prost'; then
  echo "FAIL $so links prost"; exit 1
fi
echo "ok   the FMU binary ($(du -m "$so" | cut -f1) MB) holds no zenoh or prost code"
if [ ! -x .venv-fmi/bin/python ]; then
  python3 -m venv .venv-fmi
  .venv-fmi/bin/pip install --quiet "fmpy==0.3.32"
fi
bin="${CARGO_TARGET_DIR:-target}/release"
scratch=$(mktemp -d)
.venv-fmi/bin/fmpy validate target/fmu/PlungeDEM.fmu
.venv-fmi/bin/python tests/fmu/check_fmu.py target/fmu/PlungeDEM.fmu "$bin/dem-node" "$scratch"
.venv-fmi/bin/python tests/fmu/example_master.py target/fmu/PlungeDEM.fmu
# The pair: the fluid FMU for both scenes, the DEM FMU for the wet dump, and `plunge run`
# (the nodes with their Zenoh link) to compare with.
scripts/build-fluid-fmu.sh launch/scenes/bead_settling.toml target/fmu/PlungeFluid.fmu
scripts/build-fluid-fmu.sh launch/scenes/wet_dump.toml target/fmu/wet/PlungeFluid.fmu
scripts/build-fmu.sh launch/scenes/wet_dump.toml target/fmu/wet/PlungeDEM.fmu
so="${CARGO_TARGET_DIR:-target}/release/libfluid_fmu.so"
if strings "$so" | grep -qE 'zenoh|prost'; then
  echo "FAIL $so links zenoh or prost (build fluid-fmu alone: scripts/build-fluid-fmu.sh)"; exit 1
fi
cargo build --release -p plunge-launch -p dem-node -p fluid-node
.venv-fmi/bin/python tests/fmu/check_pair.py target/fmu/PlungeDEM.fmu target/fmu/PlungeFluid.fmu \
  target/fmu/wet/PlungeDEM.fmu target/fmu/wet/PlungeFluid.fmu "$bin/plunge" "$scratch"
rm -rf "$scratch"
