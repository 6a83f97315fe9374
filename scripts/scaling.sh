#!/usr/bin/env bash
# How cost grows with particles and cells on this machine (issue 18 item 4, docs/scaling.md).
#   DEM: a cubic block of N 3 mm beads resting on a floor (every bead in contact, the dense
#        phase of a dump), N = 10^3 … 10^6, 1 and 2 threads; the time per step from two
#        runs of different length (so set-up is not counted), and the peak memory.
#   fluid: `fluid-node bench` (the lid-driven cavity) on n^3 cells, n = 10, 22, 46, 64, 100.
#   exchange: one coupling exchange over Zenoh on loopback vs frame size (exchange_bench).
# Usage: scripts/scaling.sh [OUT]   (OUT/scaling.csv and the tables on stdout; ~8 min)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/scaling}
mkdir -p "$out"
cargo build --release --workspace >/dev/null
bin="${CARGO_TARGET_DIR:-target}/release"
scene() { # scene N STEPS
python3 - "$1" "$2" <<'PY'
import sys
n, steps = int(sys.argv[1]), int(sys.argv[2])
d, s, dt = 0.003, 0.003 * 1.001, 2e-5
side = round(n ** (1 / 3))
L = side * s
print(f'''title = "scaling block of {side}^3 beads"
[run]
duration = {steps * dt:.10g}
seed = 1
[domain]
lo = [0.0, 0.0, 0.0]
hi = [{L * 1.2:.6g}, {L * 1.2:.6g}, {L * 1.5:.6g}]
walls = ["x-", "x+", "y-", "y+", "z-"]
[timestep]
dt = {dt}
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
friction = 0.3
restitution = 0.9
[[particles]]
name = "beads"
material = "glass"
diameter = {d}
release = {{ kind = "box", center = [{L * 0.6:.6g}, {L * 0.6:.6g}], size = [{L:.6g}, {L:.6g}], bottom = 0.0, bulk_volume = {L ** 3:.6g}, packing = "cubic", gap = 0.001 }}
[output]
interval = 1.0
''')
PY
}
timed() { # timed THREADS STEPS N -> "seconds kB"
  scene "$3" "$2" > "$out/s.toml"
  rm -rf "$out/o"
  /usr/bin/time -f "%e %M" -o "$out/t.txt" "$bin/dem-node" run "$out/s.toml" --out "$out/o" --quiet --threads "$1" >/dev/null 2>&1
  cat "$out/t.txt"
}
echo "kind,size,threads,seconds_per_step,rate,peak_MB" > "$out/scaling.csv"
echo "| particles | threads | s per step | particle-steps/s | peak memory |"
echo "|---|---|---|---|---|"
for n in 1000 10000 100000 1000000; do
  short=100; long=400
  [ "$n" -ge 1000000 ] && { short=20; long=120; }
  count=$(scene "$n" 1 > "$out/s.toml"; "$bin/dem-node" check "$out/s.toml" | sed -n 's/.*beads: \([0-9]*\) particles.*/\1/p')
  for th in 1 2; do
    read -r t1 _ <<<"$(timed "$th" "$short" "$n")"
    read -r t2 m <<<"$(timed "$th" "$long" "$n")"
    python3 - "$count" "$th" "$t1" "$t2" "$short" "$long" "$m" "$out/scaling.csv" <<'PY'
import sys
n, th, t1, t2, s, l, m, csv = sys.argv[1:]
per = (float(t2) - float(t1)) / (int(l) - int(s))
rate = int(n) / per if per > 0 else float("nan")
print(f"| {int(n):,} | {th} | {per:.3e} | {rate:.3e} | {int(m) / 1024:.0f} MB |")
open(csv, "a").write(f"dem,{n},{th},{per:.4e},{rate:.4e},{int(m) / 1024:.0f}\n")
PY
  done
done
echo
echo "| cells | threads | s per step | cell-steps/s |"
echo "|---|---|---|---|"
for n in 10 22 46 64 100; do
  steps=20; [ "$n" -ge 100 ] && steps=6
  for th in 1 2; do
    rate=$("$bin/fluid-node" bench --n "$n" --steps "$steps" --threads "$th" 2>/dev/null | sed -n 's/^cell-steps\/s: //p')
    python3 - "$n" "$th" "$rate" "$out/scaling.csv" <<'PY'
import sys
n, th, rate, csv = sys.argv[1:]
cells = int(n) ** 3
print(f"| {cells:,} | {th} | {cells / float(rate):.3e} | {float(rate):.3e} |")
open(csv, "a").write(f"fluid,{cells},{th},{cells / float(rate):.4e},{float(rate):.4e},\n")
PY
  done
done
echo
cargo run --release -q -p plunge-proto --example exchange_bench
rm -rf "$out/o" "$out/s.toml" "$out/t.txt"
