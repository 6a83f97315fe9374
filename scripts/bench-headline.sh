#!/bin/bash
# Issue 17's headline, measured as the issue states it: the paper box (`box30_v16.2.toml`)
# and the whole `plunge study paper` *as they were on main when the issue was filed*
# (commit eb7d5ae: 287 beads by random addition, a 20 x 20 x 33 grid, Di Felice drag, the
# serial scheme), run by today's binaries, in both schemes ("choose the scheme that wins,
# and report both"), and with the fluid forces held per frame (decision 74). Then the
# shipped scenes (638 poured beads on 24 x 24 x 40, parallel, held) for comparison.
#
# Prints one row per run: wall time and the ratio to the target (5 s for the box, 45 s for
# the study; below 1.00 meets it). The study's verdicts of each variant are compared with
# the filed serial run's (trends.csv). Takes about 6 minutes on this 2-core machine.
#
# usage: scripts/bench-headline.sh [REPEAT]   (REPEAT box runs per variant, fastest kept;
#        default 2). Needs the git history (not a shallow clone) and python3.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
repeat=${1:-2}
filed=eb7d5ae92c41f2231f2f9d917bfd5d7674521121
git -C "$root" cat-file -e "$filed^{commit}" 2>/dev/null || {
  echo "bench-headline.sh: commit $filed (main when issue 17 was filed) is not in this clone; fetch the full history (git fetch --unshallow)" >&2
  exit 2
}
(cd "$root" && cargo build --release -q -p plunge-launch -p dem-node -p fluid-node)
plunge="$root/target/release/plunge"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The filed scene set, and its two variants.
mkdir -p "$work/src"
git -C "$root" archive "$filed" launch/scenes/paper | tar -x -C "$work/src"
variant() { # name, sed expression applied to every scene's `scheme = "serial"` line
  cp -r "$work/src/launch/scenes/paper" "$work/$1"
  sed -i "$2" "$work/$1"/*.toml
}
variant filed_serial 's/^scheme = "serial"/scheme = "serial"/'
variant filed_parallel 's/^scheme = "serial"/scheme = "parallel"/'
variant filed_parallel_held 's/^scheme = "serial"/scheme = "parallel"\nfluid_forces = "per_exchange"/'
grep -q '^scheme = "parallel"' "$work/filed_parallel/box30_v16.2.toml" || {
  echo "bench-headline.sh: the filed scenes have no 'scheme = \"serial\"' line to vary" >&2
  exit 2
}

seconds() { python3 -c "import time; print(f'{time.time() - $1:.2f}')"; }
ratio() { python3 -c "print(f'{$1 / $2:.2f}')"; }

echo "| run | scenes | wall (s) | / target |"
echo "|---|---|---|---|"
box() { # label, scene file, scenes
  local best="" slug=${1//[^a-z]/_}
  for r in $(seq "$repeat"); do
    local t0
    t0=$(python3 -c 'import time; print(time.time())')
    "$plunge" run "$2" --out "$work/box-$slug-$r" --quiet > /dev/null 2>&1
    local w
    w=$(seconds "$t0")
    if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if $w < $best else 1)"; then best=$w; fi
  done
  echo "| paper box, $1 | $3 | $best | $(ratio "$best" 5) |"
}
box "serial (as filed)" "$work/filed_serial/box30_v16.2.toml" "filed"
box "parallel" "$work/filed_parallel/box30_v16.2.toml" "filed"
box "parallel, held forces" "$work/filed_parallel_held/box30_v16.2.toml" "filed"
box "shipped" "$root/launch/scenes/paper/box30_v16.2.toml" "shipped"

study() { # label, scene folder, scenes
  local t0 slug=${1//[^a-z]/_}
  t0=$(python3 -c 'import time; print(time.time())')
  # Exit status 1 only says a trend does not hold; the verdicts are compared below.
  "$plunge" study paper --scenes "$2" --out "$work/study-$slug" > "$work/study-$slug.log" 2>&1 || true
  [ -f "$work/study-$slug/trends.csv" ] || { echo "study $1 failed: $(tail -3 "$work/study-$slug.log")" >&2; exit 1; }
  local w
  w=$(seconds "$t0")
  echo "| plunge study paper, $1 | $3 | $w | $(ratio "$w" 45) |"
}
study "serial (as filed)" "$work/filed_serial" "filed"
study "parallel" "$work/filed_parallel" "filed"
study "parallel, held forces" "$work/filed_parallel_held" "filed"
# The shipped scenes pour their fills; a dem-node build starts a new fill cache
# (~/.cache/plunge, decision 71), so the first study after a build pours them too.
study "shipped, first run (pours unless cached)" "$root/launch/scenes/paper" "shipped"
study "shipped, fills cached" "$root/launch/scenes/paper" "shipped"

echo
echo "Verdicts against the filed serial study (= same, ! flipped; the largest relative change of its numbers):"
python3 - "$work" <<'PY'
import csv, re, sys
num = re.compile(r"-?\d+\.\d+")
def load(p):
    return {r["id"]: (r["holds"], [float(x) for x in num.findall(r["numbers"])])
            for r in csv.DictReader(open(p))}
slug = lambda name: re.sub(r"[^a-z]", "_", name)
ref = load(f"{sys.argv[1]}/study-{slug('serial (as filed)')}/trends.csv")
for name in ["parallel", "parallel, held forces"]:
    other = load(f"{sys.argv[1]}/study-{slug(name)}/trends.csv")
    cells = []
    for k, (h, xs) in ref.items():
        h2, ys = other[k]
        d = max((abs(y - x) / abs(x) for x, y in zip(xs, ys) if x), default=0.0)
        cells.append(f"{k} {'=' if h == h2 else '!'} {100 * d:.1f} %")
    print(f"  {name}: " + ", ".join(cells))
PY
