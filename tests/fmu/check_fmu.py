#!/usr/bin/env python3
"""Check the Plunge DEM FMU with FMPy (pinned in .ci/run): validation, layout, exported
symbols, capability flags read back from the XML, a dry dump equal to dem-node's own run,
FMU state save/restore and serialization, and bad calls that must fail cleanly.

Usage: check_fmu.py FMU DEM_NODE_BINARY SCRATCH_DIR
Prints one line per check and "fmu: N passed, M failed"; exit status 1 on any failure.
"""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

FMU, DEM_NODE, SCRATCH = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
REPO = Path(__file__).resolve().parents[2]
from fmu_checks import FMI3_FUNCTIONS, check, exported_functions, run_check, tally  # noqa: E402

md = read_model_description(str(FMU))
vr = {v.name: v.valueReference for v in md.modelVariables}
unzipped = extract(str(FMU))

# 1. FMPy's own validation.
problems = validate_fmu(str(FMU))
check("fmpy validate finds no problems", problems == [], "; ".join(problems))

# 2. Layout (FMPy does not check it).
names = zipfile.ZipFile(FMU).namelist()
so = f"binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so"
check("modelDescription.xml at the root, the .so under binaries/x86_64-linux",
      "modelDescription.xml" in names and so in names and "resources/scene.toml" in names, str(names))

# 3. Every FMI 3.0 function is exported (FMI 3.0.1 §2.5).
missing = exported_functions(Path(unzipped) / so)
check(f"all {len(FMI3_FUNCTIONS)} fmi3 functions exported", len(FMI3_FUNCTIONS) == 75 and not missing, str(missing))

# 4. Capability flags as read back (a misspelled flag passes the XSD and reads as false).
cs = md.coSimulation
flags = {
    "canHandleVariableCommunicationStepSize": cs.canHandleVariableCommunicationStepSize,
    "canGetAndSetFMUState": cs.canGetAndSetFMUstate,
    "canSerializeFMUState": cs.canSerializeFMUstate,
}
check("capability flags true as FMPy reads them", all(flags.values()), str(flags))
# And the exact FMI 3 spellings in the XML itself (FMPy tolerates other spellings).
import xml.etree.ElementTree as ET
root = ET.fromstring(zipfile.ZipFile(FMU).read("modelDescription.xml"))
attrs = root.find("CoSimulation").attrib
spelled = {k: attrs.get(k) for k in flags}
check("capability flags spelled as FMI 3.0 spells them", all(v == "true" for v in spelled.values()), str(spelled))
check("fixedInternalStepSize is the packaged scene's DEM step (1e-4 s)",
      cs.fixedInternalStepSize is not None and abs(float(cs.fixedInternalStepSize) - 1e-4) < 1e-15,
      str(cs.fixedInternalStepSize))
check("no event mode", cs.hasEventMode in (False, None), str(cs.hasEventMode))

# 5. A dry dump for 0.2 s through simulate_fmu equals dem-node's own run (relative 1e-9).
def dry_dump():
    SCRATCH.mkdir(parents=True, exist_ok=True)
    # A fixed step that divides the 0.01 s communication step, so both runs end on the same
    # DEM step (dem-node ends on its last output frame, the FMU on the step nearest t + h).
    text = (REPO / "launch/scenes/dry_dump.toml").read_text().replace("duration = 0.6", "duration = 0.2")
    text = text.replace("[timestep]\n", "[timestep]\ndt = 2.5e-5\n")
    scene = SCRATCH / "dry_dump_02.toml"
    scene.write_text(text)
    out = SCRATCH / "dem_run"
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([str(DEM_NODE), "run", str(scene), "--out", str(out), "--quiet"], check=True,
                   capture_output=True)
    lines = (out / "metrics.csv").read_text().strip().splitlines()
    header = lines[0].split(",")
    last = dict(zip(header, map(float, lines[-1].split(","))))
    names = ["front_depth", "centroid_depth", "settling_speed", "spread_x", "spread_y",
             "roundness_diagonal", "anisotropy"]
    r = fmpy.simulate_fmu(str(FMU), fmi_type="CoSimulation", stop_time=0.2, output_interval=0.01,
                          start_values={"scene": str(scene)}, output=names + ["particle_count"])
    end = r[-1]
    worst = max(abs(end[n] - last[n]) / max(abs(last[n]), 1e-12) for n in names)
    ok = abs(end["time"] - 0.2) < 1e-12 and abs(last["t"] - 0.2) < 1e-6 and worst < 1e-9 and end["particle_count"] == 344
    return ok, f"largest relative difference {worst:.2e} over {names}, {end['particle_count']} particles"


run_check("simulate_fmu dry dump (0.2 s) equals dem-node run", dry_dump)


def slave(name="a"):
    s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=cs.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


OUT = [vr["mean_velocity_z"], vr["front_depth"], vr["kinetic_energy"]]


def steps(s, t0, n, h=0.01):
    for k in range(n):
        s.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
    return s.getFloat64(OUT) + s.getFloat64([vr["void_fraction"]], nValues=8 * 8 * 40)


# 6. State: step, save, step, restore, step again → identical; serialized into a fresh instance.
def state():
    s = slave()
    steps(s, 0.0, 5)
    saved = s.getFMUState()
    a = steps(s, 0.05, 5)
    s.setFMUState(saved)
    b = steps(s, 0.05, 5)
    blob = s.serializeFMUState(saved)
    s2 = slave("b")
    restored = s2.deserializeFMUState(blob)
    s2.setFMUState(restored)
    c = steps(s2, 0.05, 5)
    for x in (s, s2):
        x.terminate()
        x.freeInstance()
    same = list(a) == list(b) == list(c)
    return same and a[0] < 0, f"after restore {b[:3]}, in a fresh instance {c[:3]} (first run {a[:3]}), state {len(blob)} bytes"


run_check("save/restore and serialize/deserialize give identical outputs", state)


# 6b. The serialized state is the state itself: its size does not grow with the steps
# taken, and a new process restores it and continues in the same bits (issue 14; FMPy
# issues #811/#812 show importers failing on exactly this).
def state_in_new_process():
    import json
    s = slave()
    steps(s, 0.0, 5)
    early = len(s.serializeFMUState(s.getFMUState()))
    steps(s, 0.05, 25)
    saved = s.getFMUState()
    blob = s.serializeFMUState(saved)
    here = steps(s, 0.30, 10)
    s.terminate()
    s.freeInstance()
    path = SCRATCH / "fmu_state.bin"
    path.write_bytes(bytes(blob))
    r = subprocess.run([sys.executable, str(Path(__file__).with_name("restore_in_new_process.py")),
                        str(FMU), str(path), "0.30", "10", "0.01"], capture_output=True, text=True)
    if r.returncode != 0:
        return False, r.stderr.strip().splitlines()[-1:]
    there = json.loads(r.stdout)
    same = list(here) == there
    # Equal but for the variable-length step counters (postcard varints).
    return same and abs(len(blob) - early) <= 64, (f"state {early} bytes after 5 steps, {len(blob)} after 30; "
                                         f"continued here {here[:3]}, in a new process {there[:3]}")


run_check("a state serialized here continues in a new process in the same bits, and does not grow", state_in_new_process)


# 7. Bad calls fail cleanly (an error status, never a crash).
def wrong_token():
    s = FMU3Slave(guid="{not-this-fmu}", unzipDirectory=unzipped, modelIdentifier=cs.modelIdentifier)
    try:
        s.instantiate()
    except Exception as e:
        return True, type(e).__name__
    return False, "instantiated with a wrong token"


def wrong_size():
    s = slave()
    try:
        s.setFloat64([vr["fluid_velocity"]], [0.0] * 5)
    except FMICallException as e:
        s.terminate()
        s.freeInstance()
        return e.status == 3, f"status {e.status}"
    return False, "a 5-value fluid_velocity was accepted"


def wrong_state():
    s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=cs.modelIdentifier)
    s.instantiate()
    errors = []
    try:
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    except FMICallException as e:
        errors.append(e.status)
    s.enterInitializationMode()
    s.exitInitializationMode()
    try:
        s.setFloat64([vr["fluid_density"]], [1000.0])  # a fixed parameter in step mode
    except FMICallException as e:
        errors.append(e.status)
    try:
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=-1.0)
    except FMICallException as e:
        errors.append(e.status)
    s.terminate()
    s.freeInstance()
    return errors == [3, 3, 3], f"statuses {errors}"


run_check("a wrong instantiation token is refused", wrong_token)
run_check("a wrong array size is an error", wrong_size)
run_check("calls in the wrong state and a negative step are errors", wrong_state)

tally("fmu")
