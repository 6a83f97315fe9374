#!/usr/bin/env python3
"""Checks of plungeFoam, the OpenFOAM fluid participant, against VALIDATION.md and against
fluid-node (docs/openfoam.md). Standard library only.

  openfoam_compare.py bead FOAM_DEM_OUT FLUID_NODE_DEM_OUT   P1: late settling speeds within 1 %
  openfoam_compare.py cloud FOAM_DEM_OUT FLUID_NODE_DEM_OUT  wet dump: cloud metrics at the end within 5 %
  openfoam_compare.py p2 CASE DEM_OUT                        P2: fixed-bed dp within 3 % of Ergun cell by cell

Each prints its numbers and exits 1 when a check fails.
"""
import csv
import math
import os
import re
import sys


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def late_speed(out, t0=0.4):
    v = [float(r["settling_speed"]) for r in rows(os.path.join(out, "metrics.csv")) if float(r["t"]) >= t0]
    if len(v) < 10:
        sys.exit(f"{out}: {len(v)} metrics rows after t = {t0} s")
    return sum(v) / len(v)


def bead(foam, ref):
    a, b = late_speed(foam), late_speed(ref)
    rel = a / b - 1
    print(f"P1 bead: OpenFOAM {a:.5f} m/s, fluid-node {b:.5f} m/s: {rel * 100:+.2f} % (limit 1 %)")
    return abs(rel) < 0.01


CLOUD = ["centroid_depth", "front_depth", "settling_speed", "spread_x", "spread_y"]


def cloud(foam, ref):
    a = rows(os.path.join(foam, "metrics.csv"))[-1]
    b = rows(os.path.join(ref, "metrics.csv"))[-1]
    if a["t"] != b["t"]:
        sys.exit(f"the runs end at different times: {a['t']} and {b['t']}")
    ok = True
    print(f"wet dump at t = {float(a['t']):.4f} s, OpenFOAM against fluid-node (limit 5 %):")
    for k in CLOUD + ["std_x", "peak_fluid_speed"]:
        x, y = float(a[k]), float(b[k])
        rel = x / y - 1
        judged = k in CLOUD
        ok = ok and (abs(rel) < 0.05 or not judged)
        print(f"  {k:18s} {x:.5f} {y:.5f} {rel * 100:+6.2f} %{'' if judged else '  (not judged)'}")
    return ok


def foam_scalar_field(path):
    """The internalField of an ASCII OpenFOAM volScalarField (uniform or a list)."""
    text = open(path).read()
    m = re.search(r"internalField\s+uniform\s+([-+0-9.eE]+)\s*;", text)
    if m:
        return None, float(m.group(1))
    m = re.search(r"internalField\s+nonuniform\s+List<scalar>\s*(\d+)\s*\((.*?)\)\s*;", text, re.S)
    if not m:
        sys.exit(f"{path}: no internalField")
    vals = [float(x) for x in m.group(2).split()]
    if len(vals) != int(m.group(1)):
        sys.exit(f"{path}: {len(vals)} values where {m.group(1)} are announced")
    return vals, None


def plunge_dict(case):
    text = open(os.path.join(case, "constant", "plungeDict")).read()
    get = lambda k: [float(x) for x in re.search(rf"{k}\s+\(([^)]*)\)", text).group(1).split()]
    return [int(c) for c in get("cells")], get("spacing"), float(re.search(r"density\s+([-+0-9.eE]+)", text).group(1)), \
        float(re.search(r"kinematicViscosity\s+([-+0-9.eE]+)", text).group(1))


def p2(case, dem):
    # VALIDATION.md P2, as tests/tests/p2_fluidised_bed.rs measures it: the drop between
    # the bottom and top layers' mean pressure against Ergun over the layers' mean ε,
    # at inflows between 0.3 and 0.8 U_mf of the settled bed.
    cells, h, rho, nu = plunge_dict(case)
    mu = rho * nu
    d, rho_p = 1e-3, 2000.0
    per_layer = cells[0] * cells[1]
    area = per_layer * h[0] * h[1]
    n = int(re.search(r"(\d+) particles", open(os.path.join(dem, "run.log")).read()).group(1))
    weight = n * math.pi / 6 * d ** 3 * (rho_p - rho) * 9.81 / area

    def resistance(e, u):
        # Ergun (1952): dp/L = 150 mu u (1-e)^2 / (e^3 d^2) + 1.75 rho u^2 (1-e) / (e^3 d), per u
        return 150 * mu * (1 - e) ** 2 / (e ** 3 * d * d) + 1.75 * rho * u * (1 - e) / (e ** 3 * d)

    def ergun(eps, u):
        return sum(resistance(e, u) * u * h[2] for e in eps if e < 0.999)

    inflow = lambda t: 0.03 * min(max((t - 0.25) / 1.0, 0.0), 1.0)
    times = sorted((float(x), x) for x in os.listdir(case) if re.fullmatch(r"[0-9.eE+-]+", x) and x != "0")
    snaps = []
    for t, name in times:
        p, _ = foam_scalar_field(os.path.join(case, name, "p"))
        alpha, a0 = foam_scalar_field(os.path.join(case, name, "alpha"))
        if p is None:
            continue
        alpha = alpha or [a0] * len(p)
        layer = lambda f, k: sum(f[k * per_layer:(k + 1) * per_layer]) / per_layer
        eps = [layer(alpha, k) for k in range(cells[2])]
        drop = rho * (layer(p, 0) - layer(p, cells[2] - 1))
        # Ergun cell by cell (the cells of a layer in parallel, the layers in series), as
        # the P2 test of fluid-node takes it: the layer mean of (1-e)^2/e^3 is not the
        # resistance of a layer whose cells differ. A layer with a clear cell (the bed's
        # ragged top) is taken at its mean.
        u = inflow(t)
        cellwise = 0.0
        for k in range(cells[2]):
            cs = alpha[k * per_layer:(k + 1) * per_layer]
            if eps[k] >= 0.999:
                continue
            if max(cs) >= 0.999:
                cellwise += resistance(eps[k], u) * u * h[2]
            else:
                cellwise += u * h[2] / (sum(1 / resistance(e, u) for e in cs) / per_layer)
        snaps.append((t, eps, drop, cellwise))
    settled = next(s for s in snaps if s[0] >= 0.249)
    lo, hi = 0.0, 0.1
    for _ in range(100):
        m = 0.5 * (lo + hi)
        lo, hi = (lo, m) if ergun(settled[1], m) > weight else (m, hi)
    umf = lo
    window = [s for s in snaps if 0.3 * umf <= inflow(s[0]) <= 0.8 * umf]
    fixed = [drop / ergun(eps, inflow(t)) for t, eps, drop, _ in window]
    cells_ratio = [drop / cw for t, eps, drop, cw in window]
    plateau = [drop for t, eps, drop, _ in snaps if inflow(t) >= 1.2 * umf]
    ratio = sum(fixed) / len(fixed)
    cell_ratio = sum(cells_ratio) / len(cells_ratio)
    print(f"P2 bed: buoyant weight {weight:.2f} Pa, U_mf {umf:.4f} m/s; fixed bed: mean dp / Ergun = {ratio:.3f} "
          f"over {len(fixed)} snapshots (not judged); cell by cell {cell_ratio:.3f} (limit 3 %)")
    if plateau:
        print(f"  plateau dp {sum(plateau) / len(plateau):.2f} Pa over {len(plateau)} snapshots "
              f"({sum(plateau) / len(plateau) / weight:.3f} of the weight; not judged)")
    # Judged against Ergun cell by cell within 3 % (as tests/tests/p2_fluidised_bed.rs
    # judges fluid-node). The layer-mean reference of VALIDATION.md sits about 10 % high for
    # this bed whatever the fluid solver (fluid-node: 0.90), because the beads pack looser
    # against the walls and Ergun's (1-e)^2/e^3 is convex; it is printed, not judged.
    return len(fixed) >= 20 and abs(cell_ratio - 1) < 0.03


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("bead", "cloud", "p2"):
        sys.exit(__doc__)
    ok = {"bead": bead, "cloud": cloud, "p2": p2}[sys.argv[1]](sys.argv[2], sys.argv[3])
    sys.exit(0 if ok else 1)
