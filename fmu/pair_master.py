#!/usr/bin/env python3
"""The Plunge coupled pair inside an FMI master: the DEM FMU (PlungeDEM.fmu, exchange =
"faces") and the fluid FMU (PlungeFluid.fmu) stepped against each other with FMPy's API,
each output connected to the input of the same name (docs/fmu.md, "The pair").

Per communication step k (h = the DEM FMU's coupling_interval, the scene's):
  serial   (Gauss-Seidel, `scheme = "serial"`): the DEM's fields at t_k go to the fluid,
           the fluid steps to t_k+1, its velocities go to the DEM, the DEM steps;
  parallel (Jacobi, `scheme = "parallel"`): both read the other's fields at t_k, both step.
This is the order `plunge run` exchanges its frames in (docs/coupling.md), so the pair
reproduces the two nodes over Zenoh.

Usage: pair_master.py DEM_FMU FLUID_FMU [--stop T] [--scheme serial|parallel] [--out CSV]
Writes the DEM's cloud metrics per communication step (CSV) and prints a summary.
"""
import argparse
import csv
import ctypes
import sys
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

METRICS = ["front_depth", "centroid_depth", "settling_speed", "spread_x", "spread_y",
           "roundness_diagonal", "anisotropy", "mean_velocity_z", "kinetic_energy"]


class Participant:
    """One FMU: its variables by name, array sizes from its structural parameters, and
    array reads and writes through numpy buffers (no per-value Python conversion)."""

    def __init__(self, path, name):
        self.md = read_model_description(path)
        self.var = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(path),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.buffers = {}

    def vr(self, name):
        return self.var[name].valueReference

    def size(self, name):
        n = 1
        for d in self.var[name].dimensions:
            n *= int(d.start) if d.start is not None else \
                int(self.fmu.getUInt64([d.valueReference])[0])
        return n

    def names(self, causality):
        return [v.name for v in self.md.modelVariables if v.causality == causality]

    def get(self, name):
        n = self.size(name)
        buf = self.buffers.setdefault(name, np.zeros(n))
        vr = (ctypes.c_uint32 * 1)(self.vr(name))
        self.fmu.fmi3GetFloat64(self.fmu.component, vr, 1,
                                buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)
        return buf

    def set(self, name, values):
        values = np.ascontiguousarray(values, dtype=np.float64)
        vr = (ctypes.c_uint32 * 1)(self.vr(name))
        self.fmu.fmi3SetFloat64(self.fmu.component, vr, 1,
                                values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                                values.size)

    def scalar(self, name):
        return self.fmu.getFloat64([self.vr(name)])[0]


def connections(src, dst):
    """Outputs of `src` that are inputs of `dst`, by name (Float64 arrays or scalars)."""
    ins = set(dst.names("input"))
    return [n for n in src.names("output") if n in ins]


def run(dem_path, fluid_path, stop=None, scheme="serial", out=None, quiet=False):
    """Step the pair to `stop` (default: the DEM FMU's default experiment); returns the
    rows of metrics (t first) per communication step, from t = 0."""
    dem = Participant(dem_path, "dem")
    fluid = Participant(fluid_path, "fluid")
    dem.fmu.setString([dem.vr("exchange")], ["faces"])
    for a, b in (("nx", "nx"), ("ny", "ny"), ("nz", "nz")):
        na, nb = dem.fmu.getUInt64([dem.vr(a)])[0], fluid.fmu.getUInt64([fluid.vr(b)])[0]
        if na != nb:
            sys.exit(f"pair_master: the DEM FMU's {a} = {na}, the fluid FMU's {b} = {nb}")
    fluid.fmu.enterInitializationMode()
    fluid.fmu.exitInitializationMode()
    # The fluid's properties are the particle side's, as the nodes' handshake hands them on.
    dem.fmu.setFloat64([dem.vr("fluid_density"), dem.vr("fluid_viscosity")],
                       [fluid.scalar("fluid_density"), fluid.scalar("fluid_viscosity")])
    dem.fmu.enterInitializationMode()
    dem.fmu.exitInitializationMode()
    to_fluid, to_dem = connections(dem, fluid), connections(fluid, dem)
    h = dem.scalar("coupling_interval")
    stop = stop if stop is not None else float(dem.md.defaultExperiment.stopTime)
    # As the nodes' coupling plan: whole coupling steps covering the stop time.
    steps = int(np.ceil(stop / h - 1e-9))
    rows = [[0.0] + [dem.scalar(m) for m in METRICS]]
    wall = time.perf_counter()
    for k in range(steps):
        t = k * h
        if scheme == "serial":
            for n in to_fluid:
                fluid.set(n, dem.get(n))
            fluid.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            for n in to_dem:
                dem.set(n, fluid.get(n))
            dem.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        else:
            frames = {n: dem.get(n).copy() for n in to_fluid}
            for n in to_dem:
                dem.set(n, fluid.get(n))
            for n, x in frames.items():
                fluid.set(n, x)
            dem.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            fluid.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        rows.append([(k + 1) * h] + [dem.scalar(m) for m in METRICS])
        if not quiet and (k + 1) % max(1, steps // 10) == 0:
            print(f"pair_master: step {k + 1}/{steps}, t = {(k + 1) * h:.3f} s, "
                  f"front {rows[-1][1]:.4f} m, {time.perf_counter() - wall:.1f} s wall",
                  flush=True)
    for p in (dem, fluid):
        p.fmu.terminate()
        p.fmu.freeInstance()
    if out:
        with open(out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t"] + METRICS)
            w.writerows(rows)
    if not quiet:
        print(f"pair_master: {steps} steps of {h:g} s ({scheme}), connected "
              f"{len(to_fluid)} DEM → fluid and {len(to_dem)} fluid → DEM arrays, "
              f"{time.perf_counter() - wall:.1f} s wall")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dem", help="PlungeDEM.fmu")
    ap.add_argument("fluid", help="PlungeFluid.fmu")
    ap.add_argument("--stop", type=float, help="stop time (s); default the DEM FMU's")
    ap.add_argument("--scheme", choices=["serial", "parallel"], default="serial")
    ap.add_argument("--out", help="CSV of the DEM's metrics per communication step")
    a = ap.parse_args()
    run(a.dem, a.fluid, a.stop, a.scheme, a.out)


if __name__ == "__main__":
    main()
