#!/bin/bash
# The paper box (launch/scenes/paper/box30_v16.2.toml) run by Plunge and by OpenFOAM's
# DPMFoam (Debian's openfoam package, v1912) side by side, from the same poured fill:
# wall time per simulated second of each, and the cloud metrics of both at every 0.1 s.
# The DPMFoam case and how close it is to the scene: scripts/peer/dpmfoam_box30.py.
# About 5 minutes here. Run by hand (not in CI):
#   scripts/peer-dpmfoam-box30.sh [WORKDIR] [END_TIME]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
work=${1:-${TMPDIR:-/tmp}/plunge-dpmfoam}
end=${2:-0.8}
command -v DPMFoam >/dev/null || { echo "DPMFoam not found: apt-get install openfoam" >&2; exit 2; }
# Debian's binaries only need to find etc/controlDict (../shared/bench/peers/openfoam/env.sh).
export WM_PROJECT_DIR=/usr/share/openfoam WM_PROJECT=OpenFOAM WM_PROJECT_VERSION=v1912
export FOAM_ETC=/usr/share/openfoam/etc FOAM_SIGFPE=false
rm -rf "$work"; mkdir -p "$work"
cargo build --release -q -p plunge-launch -p dem-node -p fluid-node --manifest-path "$here/Cargo.toml"
scene="$work/box30.toml"
sed "s/^duration = .*/duration = $end/" "$here/launch/scenes/paper/box30_v16.2.toml" > "$scene"
t0=$(date +%s.%N)
"$here/target/release/plunge" run "$scene" --out "$work/plunge" > "$work/plunge.log" 2>&1
t1=$(date +%s.%N)
python3 "$here/scripts/peer/dpmfoam_box30.py" "$work/plunge/poured.toml" "$work/dpmfoam" --end "$end" > "$work/dpmfoam.txt"
python3 - "$work" "$end" "$(echo "$t1 - $t0" | bc)" <<'PY'
import csv, re, sys
work, end, plunge_wall = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
txt = open(f"{work}/dpmfoam.txt").read()
dpm_wall = float(re.search(r"dpmfoam wall: ([0-9.]+) s", txt).group(1))
dpm = {}
for line in txt.splitlines():
    if re.match(r"^[0-9.]+,\d+,", line):
        t, n, f, c, s, x = line.split(",")
        dpm[float(t)] = (float(f), float(c), float(s), float(x))
rows = [r for r in csv.DictReader(open(f"{work}/plunge/dem/metrics.csv"))]
cols = ["front_depth", "centroid_depth", "settling_speed", "spread_x"]
ts = [float(r["t"]) for r in rows]
def ours_at(t):
    """Plunge's metrics linearly interpolated to DPMFoam's write time t."""
    k = max(i for i in range(len(ts)) if ts[i] <= t) if t >= ts[0] else 0
    k = min(k, len(ts) - 2)
    w = (t - ts[k]) / (ts[k + 1] - ts[k])
    return tuple((1 - w) * float(rows[k][c]) + w * float(rows[k + 1][c]) for c in cols)
print(f"wall per simulated second: Plunge {plunge_wall / end:.1f} s (plunge run, both nodes, its pour included), "
      f"DPMFoam {dpm_wall / end:.1f} s (one process, one core): DPMFoam / Plunge = {dpm_wall / plunge_wall:.2f}")
print("| t (s) | front depth Plunge (interpolated to DPMFoam's times) / DPMFoam (cm) | centroid depth (cm) | settling speed (m/s) | spread x (cm) |")
print("|---|---|---|---|---|")
for t in sorted(dpm):
    a, b = ours_at(t), dpm[t]
    print(f"| {t:.4f} | {100*a[0]:.2f} / {100*b[0]:.2f} | {100*a[1]:.2f} / {100*b[1]:.2f} | {a[2]:.3f} / {b[2]:.3f} | {100*a[3]:.2f} / {100*b[3]:.2f} |")
PY
