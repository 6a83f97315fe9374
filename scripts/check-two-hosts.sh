#!/usr/bin/env bash
# A coupled run across two hosts (issue 18 item 2, docs/service.md "Across hosts"): two
# network namespaces joined by a veth pair, `plunge serve` and our DEM node in one, the
# submitting user and our fluid node in the other; the run must end in the bits of the
# same scene on one host (tests/tests/two_hosts.rs). Needs root (namespaces) and iproute2,
# which it installs with apt when missing. Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" != 0 ]; then
  echo "check-two-hosts: needs root (network namespaces); run it with sudo" >&2
  exit 2
fi
command -v ip >/dev/null || apt-get install -y --no-install-recommends iproute2 \
  || { apt-get update && apt-get install -y --no-install-recommends iproute2; }
cargo build --release --workspace
cargo test --release -p plunge-tests --test two_hosts -- --ignored
