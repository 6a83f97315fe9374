#!/usr/bin/env python3
"""Restore a serialized state of the Plunge DEM FMU in this (new) process and take N steps
of h from communication point T; print the outputs as one JSON list. Used by
check_fmu.py: FMI importers are known to fail on restores in a new process (FMPy issues
#811/#812), so the state must carry everything itself (issue 14).

Usage: restore_in_new_process.py FMU STATE_FILE T N H
"""
import json
import sys

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

fmu, blob_path, t0, n, h = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU3Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="restored")
s.instantiate()
s.enterInitializationMode()
s.exitInitializationMode()
with open(blob_path, "rb") as f:
    blob = f.read()
s.setFMUState(s.deserializeFMUState(blob))
for k in range(n):
    s.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
out = list(s.getFloat64([vr["mean_velocity_z"], vr["front_depth"], vr["kinetic_energy"]]))
out += list(s.getFloat64([vr["void_fraction"]], nValues=8 * 8 * 40))
s.terminate()
s.freeInstance()
print(json.dumps(out))
