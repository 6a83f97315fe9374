#!/usr/bin/env python3
"""Check the fluid FMU and the coupled pair in an FMI master (issue 18, item 3) with FMPy:
the fluid FMU validates and exports FMI 3.0; fmu/pair_master.py steps PlungeDEM.fmu
(exchange = "faces") against PlungeFluid.fmu and reproduces `plunge run` (the two nodes over
Zenoh) of the bead settling scene (VALIDATION.md P1), serial and parallel, and of the wet
dump to 0.5 s, at every coupling step both record; the fluid FMU's state restores in the
same bits; bad input is refused.

Usage: check_pair.py BEAD_DEM_FMU BEAD_FLUID_FMU WET_DEM_FMU WET_FLUID_FMU PLUNGE_BINARY SCRATCH
Prints one line per check and "pair: N passed, M failed"; exit status 1 on any failure.
"""
import csv
import shutil
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu_checks import check, exported_functions, run_check, tally

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "fmu"))
import pair_master  # noqa: E402

BEAD_DEM, BEAD_FLUID, WET_DEM, WET_FLUID = map(Path, sys.argv[1:5])
PLUNGE, SCRATCH = Path(sys.argv[5]), Path(sys.argv[6])
SCRATCH.mkdir(parents=True, exist_ok=True)

# The columns both write, and the relative agreement asked of them: the metrics CSV prints
# 10 significant digits, so 1e-9 is "the same numbers" (issue 18 asks P1 within 0.5 % and
# the wet dump's cloud within 2 %).
COLUMNS = ["front_depth", "centroid_depth", "settling_speed", "spread_x", "spread_y",
           "roundness_diagonal"]
SAME = 1e-9


def plunge_run(scene_text, name):
    """`plunge run` of a scene (both nodes over Zenoh on loopback): the DEM's metrics rows."""
    scene = SCRATCH / f"{name}.toml"
    scene.write_text(scene_text)
    out = SCRATCH / name
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([str(PLUNGE), "run", str(scene), "--out", str(out)], check=True,
                   capture_output=True)
    with open(out / "dem" / "metrics.csv") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def worst_difference(pair_rows, node_rows):
    """Largest relative difference over COLUMNS at the times both have (within 1e-9 s),
    and how many such times there are."""
    by_t = {round(r[0], 9): r for r in pair_rows}
    index = {m: 1 + pair_master.METRICS.index(m) for m in COLUMNS}
    worst, n = 0.0, 0
    for row in node_rows:
        p = by_t.get(round(row["t"], 9))
        if p is None:
            continue
        n += 1
        for m in COLUMNS:
            a, b = p[index[m]], row[m]
            worst = max(worst, abs(a - b) / max(abs(b), 1e-12))
    return worst, n


# 1. The fluid FMU: FMPy's validation, the layout, the 75 functions.
problems = validate_fmu(str(BEAD_FLUID))
check("fmpy validate finds no problems in the fluid FMU", problems == [], "; ".join(problems))
md = read_model_description(str(BEAD_FLUID))
unzipped = extract(str(BEAD_FLUID))
so = f"binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so"
names = zipfile.ZipFile(BEAD_FLUID).namelist()
missing = exported_functions(Path(unzipped) / so)
check("the fluid FMU's layout and all 75 fmi3 functions",
      so in names and "resources/scene.toml" in names and not missing, f"{names}, missing {missing}")
so_bytes = (Path(unzipped) / so).read_bytes()
check("the fluid FMU holds no zenoh or prost code",
      b"zenoh" not in so_bytes and b"prost" not in so_bytes, f"{len(so_bytes) >> 20} MB")


# 2. The pair reproduces `plunge run` of the bead scene, serial (the scene's scheme).
bead_text = (REPO / "launch/scenes/bead_settling.toml").read_text()
P1 = 0.3564  # VALIDATION.md P1: Schiller–Naumann terminal speed of the 3 mm bead (m/s)


def bead(scheme):
    text = bead_text.replace('scheme = "serial"', f'scheme = "{scheme}"')
    node = plunge_run(text, f"bead_{scheme}")
    pair = pair_master.run(str(BEAD_DEM), str(BEAD_FLUID), scheme=scheme, quiet=True)
    worst, n = worst_difference(pair, node)
    w = -float(np.mean([r[1 + pair_master.METRICS.index("mean_velocity_z")] for r in pair[-100:]]))
    ok = worst < SAME and n >= 60 and abs(w / P1 - 1) < 0.005
    return ok, (f"{n} common rows, largest relative difference {worst:.1e}; terminal speed "
                f"{w:.4f} m/s, P1 {P1} ({100 * (w / P1 - 1):+.2f} %)")


run_check("the FMU pair (serial) reproduces plunge run of the bead scene, P1 within 0.5 %",
          lambda: bead("serial"))
run_check("the FMU pair (parallel) reproduces plunge run of the bead scene, P1 within 0.5 %",
          lambda: bead("parallel"))


# 3. The wet dump (the README's main job), to 0.5 s: the cloud metrics at every common row.
def wet():
    text = (REPO / "launch/scenes/wet_dump.toml").read_text().replace("duration = 1.0", "duration = 0.5")
    # Metrics every 10 coupling steps, so that the node's rows fall on the pair's.
    d = read_model_description(str(WET_DEM))
    h = 40 * float(d.coSimulation.fixedInternalStepSize)
    if "substeps = 40" not in text or "interval = 0.01" not in text:
        return False, "wet_dump.toml no longer has substeps = 40 and interval = 0.01: update this check"
    text = text.replace("interval = 0.01", f"interval = {10 * h!r}", 1)
    node = plunge_run(text, "wet_05")
    # The master orders the two FMUs as the scene's scheme orders the nodes.
    scheme = "parallel" if re.search(r'^scheme = "parallel"', text, re.M) else "serial"
    pair = pair_master.run(str(WET_DEM), str(WET_FLUID), stop=0.5, scheme=scheme, quiet=True)
    worst, n = worst_difference(pair, node)
    end, last = pair[-1], node[-1]
    at_end = max(abs(end[1 + pair_master.METRICS.index(m)] / last[m] - 1) for m in COLUMNS)
    ok = worst < SAME and n >= 40 and abs(end[0] - last["t"]) < 1e-9 and at_end < 0.02
    return ok, (f"{n} common rows, largest relative difference {worst:.1e}; at t = {end[0]:.4f} s "
                f"front {end[1]:.4f} m (plunge run {last['front_depth']:.4f})")


run_check("the FMU pair reproduces plunge run of the wet dump to 0.5 s", wet)


# 4. The fluid FMU's state: save, step, restore, step again → the same; serialized too.
def fluid_slave(name="f"):
    s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


vr = {v.name: v.valueReference for v in md.modelVariables}
nz, ny, nx = 40, 8, 8
# A momentum source: a blob of downward force in the middle of the tank (N/m³).
source = np.zeros((nz + 1, ny, nx))
source[18:22, 3:5, 3:5] = -50.0


def fluid_steps(s, t0, n, h=2e-3):
    s.setFloat64([vr["face_momentum_source_z"]], list(source.ravel()))
    for k in range(n):
        s.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
    return list(s.getFloat64([vr["face_velocity_z"]], nValues=source.size)) + \
        s.getFloat64([vr["kinetic_energy"]])


def fluid_state():
    s = fluid_slave()
    fluid_steps(s, 0.0, 5)
    saved = s.getFMUState()
    a = fluid_steps(s, 0.01, 5)
    s.setFMUState(saved)
    b = fluid_steps(s, 0.01, 5)
    blob = s.serializeFMUState(saved)
    s2 = fluid_slave("g")
    s2.setFMUState(s2.deserializeFMUState(blob))
    c = fluid_steps(s2, 0.01, 5)
    for x in (s, s2):
        x.terminate()
        x.freeInstance()
    return a == b == c and a[-1] > 0, f"kinetic energy {a[-1]:.3e} J each time, state {len(blob)} bytes"


run_check("the fluid FMU's state restores and deserializes in the same bits", fluid_state)


# 5. Bad input is refused with an error status.
def bad_input():
    s = fluid_slave()
    statuses = []
    for values in ([0.0] * (nx * ny * nz), [1.0] * 5):
        try:
            s.setFloat64([vr["void_fraction"]], values)
        except FMICallException as e:
            statuses.append(e.status)
    try:
        s.doStep(currentCommunicationPoint=1.0, communicationStepSize=2e-3)  # not its time
    except FMICallException as e:
        statuses.append(e.status)
    s.terminate()
    s.freeInstance()
    t = FMU3Slave(guid="{not-this-fmu}", unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        t.instantiate()
        refused = False
    except Exception:
        refused = True
    return statuses == [3, 3, 3] and refused, f"statuses {statuses}, wrong token refused: {refused}"


run_check("ε = 0, a wrong array size, a wrong time and a wrong token are refused", bad_input)

tally("pair")
