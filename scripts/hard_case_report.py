#!/usr/bin/env python3
"""Figures of one finished coupled hard-case run (docs/hard-cases.md), as one Markdown row.

    scripts/hard_case_report.py RUN_DIR NAME V0 BEAD_DIAMETER TANK_HEIGHT

Reads RUN_DIR/dem/{energy,ledger,metrics}.csv and RUN_DIR/fluid/exchange.csv and prints:
simulated time reached, the largest rise of the energy bound above its start (as a share of
the released energy), the peak water speed against sqrt(V0^2 + 2 g H), the particles kept,
the non-finite values, the water's kinetic energy over the last half of the run (largest
value after the half-way point over the value at it), the most fluid sub-steps in one
interval, and the particle and water kinetic energy at the end over the released energy.
The energy bound is the one tests/tests/hard_cases_coupled.rs asserts:
KE_p (1 + C_m rho_f/rho_p) + PE_p (1 - rho_f/rho_p) + elastic + rho_f KE_water.
Exit status 1 when a bound fails or a value is non-finite.
"""
import csv
import math
import sys

RHO_P, RHO_F, C_M, G = 2420.0, 998.2, 0.5, 9.81


def rows(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        head = next(r)
        return head, [[float(x) for x in row] for row in r if row]


def main():
    run, name, v0, d, height = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:6])
    _, energy = rows(f"{run}/dem/energy.csv")
    _, water = rows(f"{run}/fluid/exchange.csv")
    _, ledger = rows(f"{run}/dem/ledger.csv")
    mhead, metrics = rows(f"{run}/dem/metrics.csv")
    aniso = mhead.index("anisotropy") if "anisotropy" in mhead else -1
    nonfinite = sum(not math.isfinite(v) for r in energy + water + ledger for v in r)
    nonfinite += sum(not math.isfinite(v) for r in metrics for k, v in enumerate(r) if k != aniso)
    wt = [r[1] for r in water]

    def water_ke(t):
        # nearest exchange row (exchange times are increasing)
        lo, hi = 0, len(wt) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if wt[mid] < t:
                lo = mid
            else:
                hi = mid
        k = lo if abs(wt[lo] - t) <= abs(wt[hi] - t) else hi
        return RHO_F * water[k][7]

    def bound(r):
        return ((r[1] + r[2]) * (1 + C_M * RHO_F / RHO_P) + r[3] * (1 - RHO_F / RHO_P) + r[4]
                + (water_ke(r[0]) if r[0] > 0 else 0.0))

    start = bound(energy[0])
    released = max([energy[0][1]] + [abs(energy[0][3] - r[3]) for r in energy])
    rise = max(bound(r) - start for r in energy) / released
    speed_bound = math.sqrt(v0 * v0 + 2 * G * height)
    peak_water = max(r[8] for r in water)
    vp = math.pi / 6 * d ** 3
    kept = (round(ledger[0][8] / vp), round(ledger[-1][8] / vp))
    t_end = water[-1][1]
    half = [r for r in water if r[1] >= t_end / 2]
    growth = max(r[7] for r in half) / half[0][7] if half and half[0][7] > 0 else 0.0
    substeps = int(max(r[2] for r in water))
    ke_p_end = (energy[-1][1] + energy[-1][2]) / released
    ke_w_end = RHO_F * water[-1][7] / released
    ok = nonfinite == 0 and rise <= 1e-3 and peak_water < speed_bound and kept[0] == kept[1]
    print(f"| {name} | {t_end:.2f} s | {rise:+.2e} | {peak_water:.3f} / {speed_bound:.2f} m/s "
          f"| {kept[1]} of {kept[0]} | {nonfinite} | {growth:.3f} | {substeps} "
          f"| {ke_p_end:.1e} | {ke_w_end:.1e} | {'holds' if ok else 'FAILS'} |")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
