#!/usr/bin/env python3
"""Compare the cloud metrics of runs with those of a reference run (decision 68).

    scripts/compare_metrics.py REF/dem/metrics.csv OTHER/dem/metrics.csv [...]

For each column (front and centroid depth, settling speed, spreads, roundness) it prints
the largest relative difference over the run's rows and the difference at the end.
"""
import csv
import sys

COLUMNS = ["front_depth", "centroid_depth", "settling_speed", "spread_x", "spread_y",
           "roundness_diagonal"]


def load(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    ref = load(argv[1])
    for other in argv[2:]:
        rows = load(other)
        if len(rows) != len(ref):
            sys.exit(f"{other}: {len(rows)} rows, the reference has {len(ref)}")
        parts = []
        for c in COLUMNS:
            pairs = [(float(a[c]), float(b[c])) for a, b in zip(ref[1:], rows[1:])]
            worst = max((abs(b - a) / abs(a) for a, b in pairs if a != 0.0), default=0.0)
            end = pairs[-1][1] / pairs[-1][0] - 1.0 if pairs and pairs[-1][0] else 0.0
            parts.append(f"{c}: max {100 * worst:.3f} % end {100 * end:+.3f} %")
        print(f"{other} | " + "; ".join(parts))


if __name__ == "__main__":
    main(sys.argv)
