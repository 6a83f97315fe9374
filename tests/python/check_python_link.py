#!/usr/bin/env python3
"""Check the Python binding of the Plunge link (python/plunge-link) against our nodes over
real Zenoh on loopback (issue 15 item 2):

1. the example fluid participant (examples/prescribed_flow.py) with `dem-node couple` of
   the bead scene: in still water the bead settles at the Schiller–Naumann terminal speed
   of a 3 mm, 2420 kg/m3 glass bead in water (VALIDATION.md P1, 0.3564 m/s) within 0.2 %,
   and a uniform 0.1 m/s upflow slows it by 0.1 m/s within 0.1 %;
2. a DEM participant written here with no particles against `fluid-node couple`, both
   schemes: the fluid stays at rest exactly and both ends finish cleanly;
3. the same Python fluid through the router of `plunge serve --router` (Link.open(router=…)):
   the run is done and the bead settles exactly as in the direct run;
4. the passive observer (examples/observer.py) listening while `plunge run --observer`
   runs the bead scene keyed: its recording has every channel with as many messages as
   the DEM node's own `--record`, checks clean with every MAC, and the run's outputs are
   the bytes of the same run without it.

Usage: check_python_link.py BIN_DIR SCRATCH
Prints one line per check and "python link: N passed, M failed"; exit status 1 on failure.
"""
import csv
import math
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from checks import check, finish, free_port  # noqa: E402

import numpy as np
from plunge_link import Link, Ledger, version

BIN, SCRATCH = Path(sys.argv[1]), Path(sys.argv[2])
REPO = Path(__file__).resolve().parents[2]
SCENE = REPO / "launch" / "scenes" / "bead_settling.toml"
EXAMPLE = REPO / "python" / "plunge-link" / "examples" / "prescribed_flow.py"
def settling_speed(out):
    with open(out / "metrics.csv") as f:
        rows = [r for r in csv.DictReader(f) if float(r["t"]) >= 0.4]
    return sum(float(r["settling_speed"]) for r in rows) / len(rows)


def bead(w):
    ep, rid = f"tcp/127.0.0.1:{free_port()}", f"py-flow-{int(w * 1000)}"
    fluid = subprocess.Popen([sys.executable, str(EXAMPLE), ep, rid, "8", "8", "40", "0.01",
                              "998.2", "1.0034e-6", str(w)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    out = SCRATCH / rid
    dem = subprocess.run([str(BIN / "dem-node"), "couple", str(SCENE), "--out", str(out),
                          "--run-id", rid, "--connect", ep], capture_output=True, text=True,
                         timeout=120)
    fo, fe = fluid.communicate(timeout=60)
    if dem.returncode != 0 or fluid.returncode != 0:
        raise RuntimeError(f"dem: {dem.stderr[-400:]}\nfluid: {fe[-400:]}")
    return settling_speed(out), fo


def terminal_speed():
    rho, mu, d, rp, g = 998.2, 1.0034e-6 * 998.2, 0.003, 2420.0, 9.81
    cd = lambda re: 24 / re * (1 + 0.15 * re ** 0.687) if re < 1000 else 0.44
    lo, hi = 1e-9, 10.0
    for _ in range(200):
        v = 0.5 * (lo + hi)
        drag = 0.5 * rho * cd(rho * v * d / mu) * math.pi / 4 * d * d * v * v
        lo, hi = (lo, v) if drag > (rp - rho) * math.pi / 6 * d ** 3 * g else (v, hi)
    return lo


try:
    theory = terminal_speed()
    still, said = bead(0.0)
    check("a Python fluid settles the bead at its Schiller–Naumann terminal speed",
          abs(still - theory) < 2e-3 * theory,
          f"{still:.6f} m/s against {theory:.6f} m/s ({said.splitlines()[0]})")
    up, _ = bead(0.1)
    check("a 0.1 m/s upflow shifts the settling speed by 0.1 m/s", abs(still - up - 0.1) < 1e-4,
          f"{still:.6f} -> {up:.6f} m/s")
except Exception as e:  # a failed run is a failed check, with its reason
    check("a Python fluid pairs with dem-node couple", False, str(e))


def routed(still):
    """The same Python fluid in a run of `plunge serve --router`: it joins the run's router
    as a client (Link.open(router=…)) with the run key, and the run ends as the direct one."""
    import os
    from plunge_link.service import ServiceClient
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    data = SCRATCH / "routed-service"
    serve = subprocess.Popen([str(BIN / "plunge"), "serve", "--data", str(data), "--listen",
                              endpoint, "--router"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    try:
        for line in serve.stderr:
            if line.startswith("serve: service "):
                break
        with ServiceClient(endpoint) as svc:
            r = svc.submit(SCENE, external="fluid", wait=60)
            if not r.get("routed"):
                raise RuntimeError(f"the reply does not say routed: {r}")
            env = dict(os.environ, PLUNGE_RUN_KEY=r["key"])
            fluid = subprocess.run([sys.executable, str(EXAMPLE), "--router", r["endpoint"],
                                    r["id"], "8", "8", "40", "0.01", "998.2", "1.0034e-6"],
                                   capture_output=True, text=True, timeout=120, env=env)
            if fluid.returncode != 0:
                raise RuntimeError(f"the Python fluid: {fluid.stderr[-400:]}")
            while (rec := svc.run(r["id"])[0])["state"] not in ("done", "failed", "cancelled"):
                time.sleep(0.1)
        speed = settling_speed(data / "runs" / r["id"] / "dem")
        return rec["state"], speed
    finally:
        serve.terminate()
        serve.wait(timeout=30)


try:
    state, speed = routed(still)
    check("a Python fluid joins a run through the service's router and settles the bead as directly",
          state == "done" and speed == still, f"{state}, {speed:.9f} m/s (direct {still:.9f})")
except Exception as e:
    check("a Python fluid joins a routed run", False, str(e))


def empty_dem(scheme):
    ep, rid = f"tcp/127.0.0.1:{free_port()}", f"py-dem-{scheme}"
    fluid = subprocess.Popen([str(BIN / "fluid-node"), "couple", str(SCENE), "--out",
                              str(SCRATCH / rid), "--run-id", rid, "--listen", ep],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    umax, steps, dt = 0.0, 50, 0.002
    with Link.open("dem", run_id=rid, connect=ep) as link:
        info = link.handshake_dem(dt, steps, scheme)
        g = info.grid
        zero = {f"momentum_source_{c}": np.zeros(g.faces(a)) for a, c in enumerate("xyz")}
        for k in range(steps):
            link.send(k, k * dt, dt, ledger=Ledger((0, 0, 0), (0, 0, 0), 0.0, 0.0),
                      void_fraction=np.ones(g.n_cells), void_fraction_rate=np.zeros(g.n_cells),
                      **zero)
            f = link.recv()
            umax = max(umax, max(float(np.abs(f[f"velocity_{c}"]).max()) for c in "xyz"))
        link.finish(steps)
    _, err = fluid.communicate(timeout=30)
    return umax, fluid.returncode, err


for scheme in ["serial", "parallel"]:
    try:
        umax, code, err = empty_dem(scheme)
        check(f"a Python DEM without particles leaves the fluid at rest ({scheme})",
              umax == 0.0 and code == 0 and "50 coupling steps" in err,
              f"largest speed {umax:.3e} m/s, fluid-node exit {code}")
    except Exception as e:
        check(f"a Python DEM pairs with fluid-node couple ({scheme})", False, str(e))

def observed_run():
    """examples/observer.py listening, `plunge run --observer` with both nodes connecting to
    it (keyed, recorded by the DEM node too), and the same run without an observer."""
    import os
    import secrets
    ep, rid = f"tcp/127.0.0.1:{free_port()}", "py-observe"
    env = dict(os.environ, PLUNGE_RUN_KEY=secrets.token_hex(32))
    rec = SCRATCH / "observed.mcap"
    obs = subprocess.Popen([sys.executable, str(OBSERVER), ep, rid, str(rec), "30"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = obs.stdout.readline()
    if not first.startswith("observer: run"):
        raise RuntimeError(f"the observer did not start: {first} {obs.stderr.read()[-400:]}")
    runs = {}
    for name, extra in [("observed", ["--observer", ep, "--record"]), ("plain", [])]:
        r = subprocess.run([str(BIN / "plunge"), "run", str(SCENE), "--out", str(SCRATCH / name),
                            "--run-id", rid, "--quiet", *extra], env=env, capture_output=True,
                           text=True, timeout=120)
        if r.returncode != 0:
            raise RuntimeError(f"plunge run ({name}): {r.stderr[-400:]}")
        runs[name] = (SCRATCH / name / "dem" / "metrics.csv").read_bytes()
    out, err = obs.communicate(timeout=60)
    if obs.returncode != 0:
        raise RuntimeError(f"observer: {out[-400:]} {err[-400:]}")
    key = SCRATCH / "run.key"
    key.write_text(env["PLUNGE_RUN_KEY"])
    checked = subprocess.run([str(BIN / "plunge"), "protocol", "check", str(rec), "--key-file",
                              str(key)], capture_output=True, text=True)
    show = lambda f: [l for l in subprocess.run([str(BIN / "plunge"), "protocol", "show", str(f)],
                                                capture_output=True, text=True).stdout.splitlines()
                      if l.startswith("plunge/")]
    return runs, checked, show(rec), show(SCRATCH / "observed" / "protocol.mcap")


OBSERVER = REPO / "python" / "plunge-link" / "examples" / "observer.py"
try:
    runs, checked, seen, recorded = observed_run()
    channels = lambda rows: {r.split()[0]: int(r.split()[1]) for r in rows}
    check("a passive observer records both sides of a keyed run as the DEM node's own recording has them",
          channels(seen) == channels(recorded) and len(channels(seen)) == 6,
          f"observer {channels(seen)}; DEM node {channels(recorded)}")
    check("its recording checks clean, every MAC with the run key",
          checked.returncode == 0 and "FAIL" not in checked.stdout and "ok: MACs" in checked.stdout,
          next((l for l in checked.stdout.splitlines() if "MACs" in l), checked.stdout[-300:]))
    check("the observer changes no output", runs["observed"] == runs["plain"],
          "metrics.csv identical with and without it")
except Exception as e:
    check("a passive observer records a run", False, str(e))

print(f"{version()}")
finish("python link")
