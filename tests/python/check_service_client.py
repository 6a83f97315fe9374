#!/usr/bin/env python3
"""Check the Python client of the coupling service (plunge_link.service, docs/service.md)
against a real `plunge serve` over Zenoh on loopback (issue 18 item 1):

1. a service started with a key answers no client without it ("no link");
2. with the key: a bad scene is refused at submission with the checker's message naming
   the key (`run.duration`), and nothing is queued;
3. a coupled run submitted from Python is watched to `done`; the ledger row the service
   reports is the last row of the run's dem/ledger.csv, and the Rust client
   (`plunge runs`) lists the same run in the same state;
4. a run queued behind it (a budget of two cores) is cancelled while queued: the reply
   says `queued`, and its record says cancelled before it started.

Usage: check_service_client.py BIN_DIR SCRATCH
Prints one line per check and "service client: N passed, M failed"; exit status 1 on failure.
"""
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from checks import check, finish, free_port  # noqa: E402

from plunge_link.service import ServiceClient, ServiceError

BIN, SCRATCH = Path(sys.argv[1]), Path(sys.argv[2])
REPO = Path(__file__).resolve().parents[2]
SCENE = REPO / "launch" / "scenes" / "bead_settling.toml"
SCRATCH.mkdir(parents=True, exist_ok=True)
short = SCRATCH / "bead.toml"
short.write_text(SCENE.read_text().replace("duration = 0.6", "duration = 0.3"))
bad = SCRATCH / "bad.toml"
bad.write_text(SCENE.read_text().replace("duration = 0.6", "duration = -1"))
endpoint = f"tcp/127.0.0.1:{free_port()}"
key = SCRATCH / "service.key"
serve = subprocess.Popen([str(BIN / "plunge"), "serve", "--data", str(SCRATCH / "data"),
                          "--listen", endpoint, "--cores", "2", "--new-key", str(key)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
try:
    for line in serve.stderr:
        if line.startswith("serve: service "):
            break
    try:
        with ServiceClient(endpoint, timeout=3.0) as stranger:
            stranger.runs()
        check("no answer without the service key", False, "a client without the key was answered")
    except ServiceError as e:
        check("no answer without the service key", "no link" in str(e), str(e))

    with ServiceClient(endpoint, key_file=key) as svc:
        try:
            svc.submit(bad)
            check("a bad scene is refused at submission", False, "it was queued")
        except ServiceError as e:
            check("a bad scene is refused at submission, naming the key",
                  "run.duration" in str(e) and svc.runs() == [], str(e))

        first = svc.submit(short)["id"]
        second = svc.submit(short)["id"]
        was = svc.cancel(second)
        rec2, _ = svc.run(second)
        check("a queued run is cancelled at once",
              was == "queued" and rec2["state"] == "cancelled", f"was {was}; now {rec2['state']}: {rec2['reason']}")

        final = svc.watch(first, on_change=None)
        rec, ledger = svc.run(first)
        with open(Path(rec["out"]) / "dem" / "ledger.csv") as f:
            rows = list(csv.reader(f))
        last = list(zip(rows[0], rows[-1]))
        check("a run submitted from Python ends done, with the ledger's last row",
              final["state"] == "done" and ledger == last,
              f"{final['state']}; ledger step {dict(ledger).get('step')} of {len(rows) - 1} rows")
        listed = subprocess.run([str(BIN / "plunge"), "runs", "--service", endpoint, "--key-file",
                                 str(key)], capture_output=True, text=True).stdout
        states = {l.split()[0]: l.split()[1] for l in listed.splitlines()[1:] if l.strip()}
        check("the Rust client lists the same runs and states",
              states == {r["id"]: r["state"] for r in svc.runs()}, str(states))
        as_json = subprocess.run([str(BIN / "plunge"), "runs", "--json", "--service", endpoint,
                                  "--key-file", str(key)], capture_output=True, text=True).stdout
        theirs, ours = json.loads(as_json), svc.runs()
        diff = [(r["id"], k, r[k], o.get(k)) for r, o in zip(theirs, ours) for k in r if r[k] != o.get(k)]
        check("`plunge runs --json` gives the records the Python client gets",
              len(theirs) == len(ours) and not diff, f"{len(theirs)} records; differences: {diff}")
finally:
    serve.terminate()
    serve.wait(timeout=30)

finish("service client")
