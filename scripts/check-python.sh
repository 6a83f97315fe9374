#!/usr/bin/env bash
# Install the Python binding of the link (python/plunge-link) into .venv-py and check it
# against our nodes over Zenoh on loopback (tests/python/check_python_link.py), and the
# coupling service's client (plunge_link.service) against `plunge serve`
# (tests/python/check_service_client.py).
# Usage: scripts/check-python.sh   (needs target/release with the nodes and libplunge_link.so)
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/release"
# The whole workspace, as CI builds it: a subset would unify other features and rebuild.
cargo build --release --workspace
if [ ! -x .venv-py/bin/python ]; then
  python3 -m venv .venv-py
fi
.venv-py/bin/pip install --quiet "./python/plunge-link[service]"
scratch=$(mktemp -d)
PLUNGE_LINK_LIBRARY="$PWD/$bin/libplunge_link.so" .venv-py/bin/python tests/python/check_python_link.py "$bin" "$scratch"
# The coupling service's Python client against a real `plunge serve`.
PLUNGE_LINK_LIBRARY="$PWD/$bin/libplunge_link.so" .venv-py/bin/python tests/python/check_service_client.py "$bin" "$scratch/service"
rm -rf "$scratch"
