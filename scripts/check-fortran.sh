#!/usr/bin/env bash
# Build the Fortran example on the Plunge link (link-c/fortran/plunge_link.f90 +
# link-c/examples/prescribed_flow.f90) with gfortran and check it against our nodes:
# `plunge protocol conform` (every rule of the fluid role, keyed) and the P1 bead in still
# water against dem-node couple (settling speed within 0.2 % of VALIDATION.md's 0.3564 m/s);
# and the Fortran passive observer (link-c/examples/observer.f90) watching a keyed
# `plunge run --observer` of the bead scene: both sides' frames, one per coupling step.
# Usage: scripts/check-fortran.sh   (needs gfortran: apt-get install -y gfortran)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v gfortran >/dev/null || { echo "gfortran not installed: apt-get install -y gfortran" >&2; exit 2; }
bin="${CARGO_TARGET_DIR:-target}/release"
cargo build --release --workspace
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
gfortran -Wall -Werror -std=f2018 -J "$scratch" link-c/fortran/plunge_link.f90 link-c/examples/prescribed_flow.f90 \
  -L "$bin" -Wl,-rpath,"$PWD/$bin" -lplunge_link -o "$scratch/prescribed_flow_f"
echo "ok   the Fortran example builds with gfortran -std=f2018 -Wall -Werror"
"$bin"/plunge protocol conform --role fluid --out "$scratch/conform" \
  --command "$scratch/prescribed_flow_f connect {endpoint} {run_id} 4 4 10 0.01 0 0 0 998.2 1.0034e-6" | tail -1
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$scratch/prescribed_flow_f" listen "tcp/127.0.0.1:$port" fortran-p1 8 8 40 0.01 0 0 0 998.2 1.0034e-6 > "$scratch/f.log" &
fpid=$!
"$bin"/dem-node couple launch/scenes/bead_settling.toml --out "$scratch/dem" --run-id fortran-p1 \
  --connect "tcp/127.0.0.1:$port" 2> "$scratch/dem.log" || { cat "$scratch/dem.log"; exit 1; }
wait "$fpid"
python3 - "$scratch/dem/metrics.csv" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if float(r["t"]) >= 0.4]
v = sum(float(r["settling_speed"]) for r in rows) / len(rows)
ok = abs(v - 0.3564) < 2e-3 * 0.3564
print(f"{'ok  ' if ok else 'FAIL'} the bead settles at {v:.6f} m/s with the Fortran fluid (P1: 0.3564 m/s)")
sys.exit(0 if ok else 1)
PY
gfortran -Wall -Werror -std=f2018 -J "$scratch" link-c/fortran/plunge_link.f90 link-c/examples/observer.f90 \
  -L "$bin" -Wl,-rpath,"$PWD/$bin" -lplunge_link -o "$scratch/observer_f"
echo "ok   the Fortran observer builds with gfortran -std=f2018 -Wall -Werror"
oport=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export PLUNGE_RUN_KEY=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
mkfifo "$scratch/obs.out"
"$scratch/observer_f" "tcp/127.0.0.1:$oport" fortran-obs 120 > "$scratch/obs.out" &
opid=$!
exec 3< "$scratch/obs.out"
read -r -t 30 line <&3 && [ "$line" = "observer listening" ] || { echo "FAIL the Fortran observer did not start"; exit 1; }
"$bin"/plunge run launch/scenes/bead_settling.toml --out "$scratch/obs-run" --run-id fortran-obs \
  --observer "tcp/127.0.0.1:$oport" --quiet
seen=$(cat <&3)
wait "$opid"
unset PLUNGE_RUN_KEY
python3 - "$seen" "$scratch/obs-run/fluid/exchange.csv" <<'PY'
import re, sys
seen, steps = sys.argv[1], sum(1 for _ in open(sys.argv[2])) - 1
m = re.search(r"dem: (\d+) handshakes, (\d+) frames; fluid: (\d+) handshakes, (\d+) frames; ends: (\d+)", seen)
ok = bool(m) and int(m[1]) >= 1 and int(m[3]) >= 1 and int(m[2]) == int(m[4]) == steps and int(m[5]) == 2
print(f"{'ok  ' if ok else 'FAIL'} the Fortran observer saw both sides of a keyed run, one frame a side per coupling step ({steps}): {seen.strip()}")
sys.exit(0 if ok else 1)
PY
