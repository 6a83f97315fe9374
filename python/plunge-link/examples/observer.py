"""A passive observer that records a run (issue 15 item 2; docs/external-codes.md).

It listens on ENDPOINT; start it first, then the run with both nodes connecting to it:

    python observer.py tcp/127.0.0.1:7450 r1 run.mcap &
    PLUNGE_RUN_KEY=... plunge run SCENE --out OUT --run-id r1 --observer tcp/127.0.0.1:7450

It prints one line per 100 frames and a summary, writes every message to RECORDING (MCAP:
``plunge protocol show|check`` read it) and ends when both sides have sent STOP or ERROR,
or after TIMEOUT seconds without a message (default 60). The run key comes from
PLUNGE_RUN_KEY, as for every participant: without it a keyed run's nodes refuse the link.
"""
import sys
from collections import Counter

from plunge_link import Observer


def main():
    if len(sys.argv) < 4:
        sys.exit("usage: observer.py ENDPOINT RUN_ID RECORDING [TIMEOUT]")
    endpoint, run_id, recording = sys.argv[1:4]
    timeout = float(sys.argv[4]) if len(sys.argv) > 4 else 60.0
    seen = Counter()
    size = 0
    last = {}
    with Observer.open(run_id, listen=endpoint, record=recording) as obs:
        print(f"observer: run {run_id} on {endpoint}, recording to {recording}", flush=True)
        while obs.ends < 2:
            m = obs.next(timeout)
            if m is None:
                print(f"observer: nothing for {timeout} s; stopping", flush=True)
                break
            seen[(m.sender, m.topic)] += 1
            size += m.bytes
            if m.topic == "frame":
                last[m.sender] = (m.step, m.time)
                if m.sender == "dem" and m.step % 100 == 0:
                    print(f"observer: dem frame {m.step} at t = {m.time:.4f} s", flush=True)
            elif m.topic == "control" and m.control != "CONTROL_WAITING":
                print(f"observer: {m.sender} sent {m.control} at step {m.step}: {m.reason}", flush=True)
    for (sender, topic), n in sorted(seen.items()):
        print(f"observer: {sender} {topic}: {n}")
    print(f"observer: {sum(seen.values())} messages, {size / 1e6:.3f} MB; last frames {last}")
    return 0 if seen[("dem", "frame")] and seen[("fluid", "frame")] else 1


if __name__ == "__main__":
    sys.exit(main())
