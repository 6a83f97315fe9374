#!/usr/bin/env python3
"""A fluid participant in Python: a prescribed uniform flow (0, 0, W) on the grid the DEM
scene expects (still water by default). It takes the DEM node's frames and answers with
face velocities; the momentum source is read (and its ledger checked) but not acted on,
as a prescribed flow does not feel the particles.

Usage: prescribed_flow.py [--router] ENDPOINT RUN_ID NX NY NZ H RHO NU [W]
(listens on ENDPOINT; `dem-node couple SCENE --run-id RUN_ID --connect ENDPOINT`. With
--router, ENDPOINT is the run's router, `plunge serve --router`, joined as its client.)
"""
import sys

import numpy as np
from plunge_link import Grid, Link, LinkError, version

routed = sys.argv[1:2] == ["--router"]
args = sys.argv[2:] if routed else sys.argv[1:]
endpoint, run_id = args[0], args[1]
nx, ny, nz = (int(x) for x in args[2:5])
h, rho, nu = (float(x) for x in args[5:8])
w = float(args[8]) if len(args) > 8 else 0.0
grid = Grid((nx, ny, nz), (0.0, 0.0, 0.0), (h, h, h))
u = {f"velocity_{c}": np.zeros(grid.faces(a)) for a, c in enumerate("xyz")}
u["velocity_z"][:] = w
where = {"router": endpoint} if routed else {"listen": endpoint}
with Link.open("fluid", run_id=run_id, **where) as link:
    try:
        run = link.handshake_fluid(grid, ["slip"] * 4 + ["inflow", "outflow"], rho, nu)
    except LinkError as e:
        print(f"handshake: {e}", file=sys.stderr)
        link.close()
        sys.exit(3)  # docs/protocol.md: a participant refused at the handshake exits 3
    print(f"{version()}: {run.steps} steps of {run.interval} s, "
          f"{'parallel' if run.parallel else 'serial'} scheme", flush=True)
    volume = 0.0
    for k in range(run.first_step, run.steps):
        # The time of the frame's state: parallel, sent before the interval (t_k); serial,
        # after it (t_k+1).
        if run.parallel:
            link.send(k, k * run.interval, run.interval, **u)
        frame = link.recv()
        assert frame.step == k and frame["void_fraction"].size == grid.n_cells
        volume = frame.ledger.particle_volume
        if not run.parallel:
            link.send(k, (k + 1) * run.interval, run.interval, **u)
    print(f"particle volume {volume:.6e} m3", flush=True)
    link.finish(run.steps)
