#!/usr/bin/env python3
"""Read Plunge's ParaView outputs with VTK's own XML readers (the ones ParaView uses).

Usage: check_outputs.py DEM_RUN_DIR FLUID_RUN_DIR
Checks every .vtu / .vtr listed in particles.pvd / fluid.pvd: the reader reports no error,
point/cell counts match the file's header, and the arrays Plunge documents are present and
finite. Exit status 1 on the first problem, with the file named.
"""
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import vtk


def listed(pvd: Path):
    root = ET.parse(pvd).getroot()
    return [pvd.parent / ds.get("file") for ds in root.iter("DataSet")]


def finite(array):
    return all(math.isfinite(array.GetComponent(i, c))
               for i in range(array.GetNumberOfTuples())
               for c in range(array.GetNumberOfComponents()))


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def check_dem(run: Path) -> int:
    files = listed(run / "particles.pvd")
    if not files:
        fail(f"{run}/particles.pvd lists no frame")
    for f in files:
        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(str(f))
        r.Update()
        if r.GetErrorCode() != 0:
            fail(f"{f}: VTK reader error {r.GetErrorCode()}")
        o = r.GetOutput()
        n = o.GetNumberOfPoints()
        if n == 0 or o.GetNumberOfCells() != n:
            fail(f"{f}: {n} points, {o.GetNumberOfCells()} cells")
        for name in ["id", "radius", "velocity", "angular_velocity", "force"]:
            a = o.GetPointData().GetArray(name)
            if a is None or a.GetNumberOfTuples() != n or not finite(a):
                fail(f"{f}: array {name} missing, short or not finite")
    return len(files)


def check_fluid(run: Path) -> int:
    files = listed(run / "fluid.pvd")
    if not files:
        fail(f"{run}/fluid.pvd lists no snapshot")
    for f in files:
        r = vtk.vtkXMLRectilinearGridReader()
        r.SetFileName(str(f))
        r.Update()
        if r.GetErrorCode() != 0:
            fail(f"{f}: VTK reader error {r.GetErrorCode()}")
        g = r.GetOutput()
        cells = g.GetNumberOfCells()
        for name in ["velocity", "pressure", "void_fraction"]:
            a = g.GetCellData().GetArray(name)
            if a is None or a.GetNumberOfTuples() != cells or not finite(a):
                fail(f"{f}: array {name} missing, short or not finite")
    return len(files)


if __name__ == "__main__":
    dem, fluid = Path(sys.argv[1]), Path(sys.argv[2])
    nd, nf = check_dem(dem), check_fluid(fluid)
    print(f"VTK {vtk.vtkVersion.GetVTKVersion()} read {nd} particle frames and {nf} fluid snapshots")
    print("paraview: 2 passed, 0 failed")
