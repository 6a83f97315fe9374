#!/usr/bin/env python3
"""Where the threads of a DEM step go: reads the trace of `dem-node bench` built with
`--features region-trace` (one line per parallel task: region, rayon thread, start and end
in ns, and for a domain's sweep and kicks the domain) and prints, per region, its span per
step and each thread's busy time, how late it started and how early it ended; the step's
time outside the regions (serial work and the gaps between them); and per force domain its
busy time a step (sweep and kicks) and how far apart the domains end, step by step
(decision 91).

    cargo build --release -p dem-node --features region-trace
    PLUNGE_REGION_TRACE=/tmp/trace.txt target/release/dem-node bench --threads 2 --steps 4000
    scripts/trace-dem-regions.py /tmp/trace.txt [--skip 200]

Region 0 is the whole step (on the thread that runs it); a list build (5) is timed on that
thread as a whole, its own parallel parts included.
"""
import argparse
import bisect
import collections

NAMES = {1: "kick + drift", 2: "cross pairs", 3: "sweep", 4: "kicks", 5: "list build"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trace", help="file written by dem-node bench under PLUNGE_REGION_TRACE")
    ap.add_argument("--skip", type=int, default=200, help="steps left out at the start (default 200)")
    args = ap.parse_args()
    with open(args.trace) as f:
        rows = [tuple(map(int, line.split())) for line in f if line.strip()]
    # region, thread, start, end; the domain (or -1) in a fifth column.
    recs = [r[:4] for r in rows]
    domain_of = {r[:4]: r[4] for r in rows if len(r) > 4 and r[4] >= 0}
    steps = sorted((r for r in recs if r[0] == 0), key=lambda r: r[2])[args.skip:]
    tasks = sorted((r for r in recs if r[0] != 0), key=lambda r: r[2])
    if not steps:
        raise SystemExit(f"{args.trace}: no steps after the first {args.skip}")
    starts = [t[2] for t in tasks]
    threads = sorted({t[1] for t in tasks})
    per = collections.defaultdict(collections.Counter)
    total, covered = 0, 0
    domain_busy = collections.Counter()
    apart = []
    for _, _, a, b in steps:
        total += b - a
        by = collections.defaultdict(list)
        ends = {}
        for t in tasks[bisect.bisect_left(starts, a):bisect.bisect_right(starts, b)]:
            by[t[0]].append(t)
            d = domain_of.get(t)
            if d is not None:
                domain_busy[d] += t[3] - t[2]
                ends[d] = max(ends.get(d, 0), t[3])
        if len(ends) > 1:
            apart.append(max(ends.values()) - min(ends.values()))
        for region, ts in by.items():
            lo, hi = min(t[2] for t in ts), max(t[3] for t in ts)
            covered += hi - lo
            g = per[region]
            g["n"] += 1
            g["span"] += hi - lo
            seen = collections.defaultdict(lambda: [None, 0, 0])
            for _, th, s, e in ts:
                x = seen[th]
                x[0] = s if x[0] is None else min(x[0], s)
                x[1] = max(x[1], e)
                x[2] += e - s
            for th, (s, e, busy) in seen.items():
                g[f"busy{th}"] += busy
                g[f"late{th}"] += s - lo
                g[f"early{th}"] += hi - e
            g["threads"] += len(seen)
    n = len(steps)
    print(f"{n} steps: {total / n / 1e3:.1f} us per step, {covered / n / 1e3:.1f} us in the regions below, "
          f"{(total - covered) / n / 1e3:.1f} us outside them")
    for region, g in sorted(per.items()):
        c = g["n"]
        cols = "; ".join(
            f"thread {th}: busy {g[f'busy{th}'] / c / 1e3:.1f}, late {g[f'late{th}'] / c / 1e3:.1f}, "
            f"early {g[f'early{th}'] / c / 1e3:.1f}"
            for th in threads
        )
        print(f"{NAMES.get(region, region):12s} {c / n:5.2f} per step, span {g['span'] / c / 1e3:7.1f} us "
              f"({g['threads'] / c:.2f} threads): {cols}")
    if apart:
        busy = ", ".join(f"domain {d}: {domain_busy[d] / n / 1e3:.1f}" for d in sorted(domain_busy))
        print(f"force domains, sweep and kicks busy per step (us): {busy}")
        apart.sort()
        q = lambda f: apart[min(len(apart) - 1, int(f * len(apart)))] / 1e3
        print(f"the domains' ends apart per step (us): median {q(0.5):.1f}, p90 {q(0.9):.1f}, "
              f"p99 {q(0.99):.1f}, mean {sum(apart) / len(apart) / 1e3:.1f}")


if __name__ == "__main__":
    main()
