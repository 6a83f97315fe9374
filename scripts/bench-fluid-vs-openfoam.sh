#!/usr/bin/env bash
# Side-by-side fluid benchmark: OpenFOAM icoFoam (Debian package `openfoam`, GAMG pressure
# solver, one rank) and `fluid-node bench` on the 3D lid-driven cavity at Re = 100 from rest,
# 64³ cells, in one run on the same machine; prints cells·steps/s and the ratio. Accuracy
# beside speed: the quasi-2D 64² cavity against Ghia et al. (1982), max deviation of u on the
# vertical centreline, for both codes, and the wall time each takes per simulated second,
# counted in the cavity's own time unit L/U (icoFoam's case is L = 0.1 m, U = 1 m/s, 2.5 s;
# ours L = 1 m, U = 1 m/s, 15 s), with the ratio (issue 17: "per simulated second").
#
# Usage: scripts/bench-fluid-vs-openfoam.sh [N] [PEERS_DIR]  (default 64, ../shared/bench/peers/openfoam)
# Needs: apt-get install -y openfoam; python3. Takes about 3 minutes.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
N=${1:-64}
peers=${2:-$top/../shared/bench/peers/openfoam}
command -v icoFoam >/dev/null || { echo "icoFoam not installed: apt-get install -y openfoam" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$peers" "$work/of"
chmod -R u+w "$work/of"
(cd "$top" && cargo build --release -q -p fluid-node)
fluid="$top/target/release/fluid-node"

echo "== speed: 3D cavity Re = 100, ${N}^3, 30 steps from rest"
of_line=$(cd "$work/of" && SCRATCH="$work" ./run_cavity3d.sh "$N" 30 1 GAMG 2>/dev/null | tail -1)
echo "icoFoam (GAMG, 1 rank): $of_line"
of_rate=$(python3 - "$work/runs/cavity3d-N$N-np1-GAMG" <<'PY'
import re, sys, pathlib
log = (pathlib.Path(sys.argv[1]) / "log.icoFoam").read_text()
times = [float(t) for t in re.findall(r"ExecutionTime = ([0-9.eE+-]+) s", log)]
steps = len(times)
# Steady per-step cost: skip the first step (mesh and field set-up).
print((steps - 1) / (times[-1] - times[0]) if steps > 2 else float("nan"))
PY
)
of_rate=$(python3 -c "print($of_rate * $N**3)")
for t in 1 2; do
  r=$("$fluid" bench --threads "$t" --n "$N" --steps 30 2>/dev/null | awk -F': ' '/^cell-steps/ {print $2}')
  printf "fluid-node %d thread(s): %.3e cell-steps/s, icoFoam 1 rank %.3e: ratio %.2f\n" "$t" "$r" "$of_rate" "$(python3 -c "print($r/$of_rate)")"
done

echo "== accuracy: quasi-2D cavity Re = 100, 64², u on x = 0.5 against Ghia"
(cd "$work/of" && SCRATCH="$work" ./run_cavity2d.sh 64 2>/dev/null | tail -4) || echo "icoFoam 2D run failed"
t0=$(date +%s.%N)
"$fluid" run "$top/launch/scenes/fluid_cavity_re100.toml" --out "$work/ours" 2>/dev/null
t1=$(date +%s.%N)
python3 - "$work/ours/centreline.csv" "$work/runs/cavity2d-N64/time.icoFoam" "$t0" "$t1" <<'PY'
import sys
ghia = [(0.9766, 0.84123), (0.9531, 0.68717), (0.8516, 0.23151), (0.7344, 0.00332),
        (0.6172, -0.13641), (0.5000, -0.20581), (0.4531, -0.21090), (0.2813, -0.15662),
        (0.1719, -0.10150), (0.1016, -0.06434), (0.0625, -0.04192)]
rows = [tuple(map(float, l.split(","))) for l in open(sys.argv[1]).read().splitlines()[1:]]
def u_at(z):
    for (z0, u0), (z1, u1) in zip(rows, rows[1:]):
        if z0 <= z <= z1:
            return u0 + (u1 - u0) * (z - z0) / (z1 - z0)
    return rows[-1][1]
dev = max(abs(u_at(y) - u) for y, u in ghia)
print(f"fluid-node 64x64: max deviation from Ghia {dev:.4f}")
# Wall time per simulated time unit L/U, both whole runs (start-up and outputs included).
of_wall = float(open(sys.argv[2]).read().split("wall_s=")[1].split()[0])
ours_wall = float(sys.argv[4]) - float(sys.argv[3])
of_units, ours_units = 2.5 / (0.1 / 1.0), 15.0 / (1.0 / 1.0)
of_per, ours_per = of_wall / of_units, ours_wall / ours_units
print(f"per simulated time unit L/U: icoFoam {of_per:.4f} s ({of_wall:.2f} s for {of_units:.0f}), "
      f"fluid-node {ours_per:.4f} s ({ours_wall:.2f} s for {ours_units:.0f}): fluid-node {of_per / ours_per:.1f}x faster")
PY
