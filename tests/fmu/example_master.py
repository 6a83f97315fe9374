#!/usr/bin/env python3
"""An example FMI master for the Plunge DEM FMU, with FMPy's low-level API: it prescribes a
fluid velocity field (uniform upward flow of 0.1 m/s in every cell), steps the FMU packaged
with launch/scenes/bead_settling.toml (one 3 mm glass bead, Schiller–Naumann drag, buoyancy,
added mass) and checks the bead's terminal velocity against VALIDATION.md P1: the slip must
be the Schiller–Naumann terminal speed 0.3564 m/s, so the bead moves at 0.1 − 0.3564 m/s
(within 3 %). It also reads the void fraction and momentum source back and checks that the
force the fluid receives balances the bead's buoyant weight at terminal speed.

Usage: example_master.py FMU        (exit status 1 when a check fails)
"""
import math
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

fmu = sys.argv[1]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU3Slave(guid=md.guid, unzipDirectory=extract(fmu),
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="master")
s.instantiate()
s.enterInitializationMode()
s.exitInitializationMode()
nx, ny, nz = s.getUInt64([vr["nx"], vr["ny"], vr["nz"]])
cells = nx * ny * nz

U = 0.1  # prescribed upward fluid velocity (m/s)
field = np.zeros((nz, ny, nx, 3))
field[..., 2] = U
h = 2e-3  # communication step: the coupling interval of the scene
t = 0.0
speeds = []
while t < 0.6 - 1e-12:
    s.setFloat64([vr["fluid_velocity"]], list(field.ravel()))
    s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    t += h
    speeds.append(s.getFloat64([vr["mean_velocity_z"]])[0])

w = float(np.mean(speeds[-100:]))  # the last 0.2 s
expected = U - 0.3564
ok1 = abs(w / expected - 1.0) < 0.03
print(f"{'ok  ' if ok1 else 'FAIL'} bead velocity {w:.4f} m/s in an upward flow of {U} m/s (expected {expected:.4f})")

eps = np.array(s.getFloat64([vr["void_fraction"]], nValues=cells))
src = np.array(s.getFloat64([vr["momentum_source"]], nValues=3 * cells)).reshape(cells, 3)
# Cell volume from the scene's grid: 8 x 8 x 40 cells over 8 x 8 x 40 cm.
vc = 1e-6
d, rho_p, rho_f, g = 3e-3, 2420.0, 998.2, 9.81
vp = math.pi / 6 * d ** 3
solid = float(np.sum(1.0 - eps)) * vc
ok2 = abs(solid / vp - 1.0) < 1e-9
print(f"{'ok  ' if ok2 else 'FAIL'} ∫(1 − ε) dV = {solid:.6e} m³, the bead's volume {vp:.6e} m³")
fz = float(np.sum(src[:, 2])) * vc
weight = (rho_p - rho_f) * g * vp
ok3 = abs(-fz / weight - 1.0) < 0.03
print(f"{'ok  ' if ok3 else 'FAIL'} the fluid receives {fz:.4e} N, minus the buoyant weight {weight:.4e} N")
s.terminate()
s.freeInstance()
sys.exit(0 if ok1 and ok2 and ok3 else 1)
